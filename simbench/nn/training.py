"""Training-loop helpers shared by every learned detector: device, learning-rate schedule, and
deterministic batches (a resumed run draws the same batches as an uninterrupted one)."""

from __future__ import annotations

import math

import numpy as np
import torch

__all__ = ["batch_indices", "cosine_lr", "resolve_device"]


def resolve_device(device: str = "auto") -> torch.device:
    """``auto`` → CUDA if available else CPU; ``cuda`` without a GPU raises ValueError."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda requested but CUDA is not available")
    if device not in ("cpu", "cuda"):
        raise ValueError(f"--device must be auto, cpu or cuda, got {device!r}")
    return torch.device(device)



def cosine_lr(step: int, total: int, lr: float) -> float:
    """Learning rate of 1-based ``step`` of ``total``: ``lr·½(1 + cos(π (step−1)/total))``."""
    return lr * 0.5 * (1.0 + math.cos(math.pi * (step - 1) / max(total, 1)))



def batch_indices(step: int, batch_size: int, n: int, seed: int) -> list[int]:
    """Dataset indices of 1-based ``step``: consecutive slices of per-epoch permutations."""
    out = []
    for k in range((step - 1) * batch_size, step * batch_size):
        epoch, pos = divmod(k, n)
        out.append(int(np.random.default_rng(seed + epoch).permutation(n)[pos]))
    return out
