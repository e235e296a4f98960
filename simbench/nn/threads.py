"""Per-call torch thread count for detectors that run a network inside ``detect``."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch

__all__ = ["torch_threads"]


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(n)``; the caller's count is restored after.

    A runner worker is one single-threaded process per core, so a detector must not leave
    torch's process-wide thread count raised behind it (it would oversubscribe the other
    workers' cores and change the count for whatever runs next). ``n`` None or 0: unchanged.
    """
    prev = torch.get_num_threads()
    if n:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if n:
            torch.set_num_threads(prev)
