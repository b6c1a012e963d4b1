"""The errors every layer raises for what a user typed or built.

:class:`ConfigError` is the one way a check says no: a one-line message that
names the key (or argument) and what is allowed. The apps print it and exit
with status 2; a library caller can catch it as a ``ValueError``.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value that is not allowed; ``str()`` is one line naming the key and what is allowed."""
