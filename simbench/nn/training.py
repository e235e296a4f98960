"""Training-loop helpers shared by every learned detector: device, learning-rate schedule, and
deterministic batches (a resumed run draws the same batches as an uninterrupted one)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import torch

__all__ = ["apply_loss", "batch_indices", "cosine_lr", "resolve_device", "restore_checkpoint"]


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


def apply_loss(opt: torch.optim.Optimizer, losses: dict[str, torch.Tensor], step: int | None = None) -> None:
    """Back-propagate ``losses["loss"]`` and take the optimiser step (gradients zeroed by the
    caller before the forward pass); a non-finite loss stops training, it never trains on."""
    if not torch.isfinite(losses["loss"]):
        terms = ", ".join(f"{k} {float(v.detach()):.4g}" for k, v in losses.items())
        raise FloatingPointError(f"non-finite loss{f' at step {step}' if step is not None else ''}: {terms}")
    losses["loss"].backward()
    opt.step()


def restore_checkpoint(ck: dict[str, Any], model: torch.nn.Module, opt: torch.optim.Optimizer, steps: int,
                       path: Path) -> tuple[int, float]:
    """Load a checkpoint's model and optimiser state (its options already checked by the caller);
    returns its step and the training wall time spent up to it. A checkpoint past ``steps``
    is an error: a run is resumed to its own length or longer, never cut back."""
    if ck["step"] > steps:
        raise ValueError(f"{path} is at step {ck['step']}, past --steps {steps}")
    model.load_state_dict(ck["model"])
    opt.load_state_dict(ck["optimizer"])
    return int(ck["step"]), float(ck.get("wall_s", 0.0))
