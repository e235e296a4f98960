"""Files that ship inside the package: the robot model, the suites, the weights, the CI baseline.

They are found with :mod:`importlib.resources`, so an installed wheel and a source checkout
resolve them the same way; nothing is looked up relative to a clone. Caches never go here:
they live in the user's cache directory (``$SIMBENCH_CACHE``, else ``$XDG_CACHE_HOME/simbench``,
else ``~/.cache/simbench``).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["package_path"]


def package_path(*parts: str) -> Path:
    """Path of a packaged file or folder, e.g. ``package_path("scenes", "table4.toml")``."""
    return Path(str(files("simbench").joinpath(*parts)))
