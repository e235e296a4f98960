"""Atomic file replacement: a reader sees the old file or the new one, never half of either.

Every writer of results, checkpoints, caches and dataset files goes through
:func:`atomic_path`: the content is written to a temporary sibling (same directory, so the
same file system) and moved onto the target with ``os.replace``, which POSIX makes atomic.
A writer that fails leaves the target untouched and removes its temporary file.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write"]


@contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write; on success it replaces ``path``.

    ``suffix`` ends the temporary name, for writers that append their own extension
    otherwise (``np.save`` adds ``.npy``, ``np.savez`` adds ``.npz``).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def atomic_write(path: str | os.PathLike[str], data: bytes | str, fsync: bool = False) -> None:
    """Write ``data`` (text is UTF-8 encoded) to ``path`` atomically; ``fsync`` before the move
    when the file must survive a power cut, not only a crash of this process."""
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data.encode() if isinstance(data, str) else data)
        if fsync:
            fh.flush()
            os.fsync(fh.fileno())
