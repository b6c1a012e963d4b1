"""``python -m hydromj.deploy``: see :mod:`hydromj.deploy.physics`."""

import sys

from hydromj.deploy.physics import main

sys.exit(main())
