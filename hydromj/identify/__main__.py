"""``python -m hydromj.identify``: see :mod:`hydromj.identify`."""

from hydromj.cli import end_process
from hydromj.identify.app import main

end_process(main())
