"""The planar nets' training loss: one term per output map (quality, cos 2θ, sin 2θ, width)."""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["LOSS_KEYS", "map_losses"]

LOSS_KEYS = ("loss", "l_q", "l_cos", "l_sin", "l_width")


def map_losses(pred: torch.Tensor, target: torch.Tensor, arch: str) -> dict[str, torch.Tensor]:
    """Per-map losses (MSE for GG-CNN, smooth L1 for GR-ConvNet) and their sum ``loss``."""
    fn = F.mse_loss if arch == "ggcnn" else F.smooth_l1_loss
    parts = {k: fn(pred[:, i], target[:, i]) for i, k in enumerate(LOSS_KEYS[1:])}
    return {"loss": sum(parts.values()), **parts}  # type: ignore[dict-item]
