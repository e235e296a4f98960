"""Crash-safe files of every trainer: atomic checkpoints and the per-step CSV loss log.

Shared by ``simbench train ga_grasp|ggcnn|grconvnet|locnet|monodepth``. A checkpoint or log is
written to a temporary sibling and moved into place with ``os.replace`` (atomic on POSIX), so
a run killed mid-write leaves the previous complete file; on resume the log is cut back to
the checkpoint's step, so it never holds a step twice.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from simbench.files import atomic_path

__all__ = ["atomic_save", "read_log", "write_log"]


def atomic_save(obj: Any, path: Path) -> None:
    """``torch.save(obj)`` to ``path`` via a temporary file and ``os.replace``."""
    with atomic_path(path) as tmp:
        torch.save(obj, tmp)


def read_log(path: Path, upto: int) -> list[dict[str, str]]:
    """Rows of the CSV log at ``path`` with ``step <= upto`` (none if the file is missing)."""
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if int(r["step"]) <= upto]


def write_log(path: Path, rows: list[dict[str, Any]], fields: Sequence[str]) -> None:
    """Rewrite the CSV log atomically: header ``fields`` and ``rows``."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields))
        w.writeheader()
        w.writerows(rows)
