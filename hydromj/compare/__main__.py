"""``python -m hydromj.compare``: see :mod:`hydromj.compare`."""

import sys

from hydromj.compare.app import main

sys.exit(main())
