"""``python -m hydromj.deploy``: see :mod:`hydromj.deploy.physics`."""

from hydromj.cli import end_process
from hydromj.deploy.physics import main

end_process(main())
