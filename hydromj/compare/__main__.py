"""``python -m hydromj.compare``: see :mod:`hydromj.compare`."""

from hydromj.cli import end_process
from hydromj.compare.app import main

end_process(main())
