"""How a command reports a user mistake: :class:`UsageError`, one line on stderr, exit 2."""

from __future__ import annotations

__all__ = ["EXIT_USAGE", "UsageError"]

EXIT_USAGE = 2


class UsageError(Exception):
    """A user mistake reported as one line with exit code 2."""
