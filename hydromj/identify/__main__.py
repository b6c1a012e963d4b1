"""``python -m hydromj.identify``: see :mod:`hydromj.identify`."""

import sys

from hydromj.identify.app import main

sys.exit(main())
