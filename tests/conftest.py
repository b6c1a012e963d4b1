"""Suite-wide set-up.

Every Python process a test starts leaves its cwd and script folder off
``sys.path`` (``PYTHONSAFEPATH``), as the suite itself does under
``python -P -m pytest``: a command tried from inside a checkout then imports
the installed hydromj, as it would for a user, never the tree next to it by
accident. A test that wants a particular tree on the path says so with
PYTHONPATH (as tests/mutation_check.py does for its mutated copies).
"""

import os

os.environ["PYTHONSAFEPATH"] = "1"
