"""Depth loss on log depth: L1 + scale-invariant log + multi-scale gradient matching.

With ``Δ = log d̂ − log d`` over the valid target pixels (mask ``m``):

    L = mean|Δ|                                        (L1 on log depth ≈ AbsRel)
      + sqrt(mean Δ² − λ (mean Δ)²),  λ = 0.85          (SILog: Eigen et al. 2014 eq. 4,
                                                          square-rooted with λ = 0.85 as in
                                                          BTS, Lee et al. 2019)
      + w_g · Σ_s mean(|∂x Δ_s| + |∂y Δ_s|)             (gradient matching: Li & Snavely 2018,
                                                          MegaDepth eq. 3; 4 scales, ×2
                                                          subsampling; w_g = 0.5 here)

L1 keeps the metric scale (the prior gives it; SILog alone would not); the gradient term
keeps object edges sharp, which the antipodal detector's silhouettes need.
"""
from __future__ import annotations

import torch

__all__ = ["depth_loss"]

SILOG_LAMBDA = 0.85   # BTS (Lee et al. 2019)
GRAD_WEIGHT = 0.5     # chosen here; MegaDepth weights its gradient term 0.5 too (α = 0.5)
GRAD_SCALES = 4       # MegaDepth uses 4 scales


def _grad_term(delta: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Σ over scales of the mean |∂Δ| where both pixels of a difference are valid."""
    total = delta.new_zeros(())
    for s in range(GRAD_SCALES):
        step = 2 ** s
        d, m = delta[..., ::step, ::step], mask[..., ::step, ::step]
        mx = m[..., :, 1:] * m[..., :, :-1]
        my = m[..., 1:, :] * m[..., :-1, :]
        gx = (d[..., :, 1:] - d[..., :, :-1]).abs() * mx
        gy = (d[..., 1:, :] - d[..., :-1, :]).abs() * my
        n = mx.sum() + my.sum()
        if n > 0:
            total = total + (gx.sum() + gy.sum()) / n
    return total


def depth_loss(log_pred: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
    """Loss terms of (B, 1, H, W) log-depth predictions vs metric targets (0 = no target).

    Returns ``{"loss", "l1", "silog", "grad"}``; zero loss if no pixel has a target.
    """
    mask = (target > 0).to(log_pred.dtype)
    n = mask.sum()
    if n == 0:
        z = log_pred.sum() * 0.0
        return {"loss": z, "l1": z, "silog": z, "grad": z}
    delta = (log_pred - torch.log(target.clamp_min(1e-6))) * mask
    l1 = delta.abs().sum() / n
    mean = delta.sum() / n
    silog = torch.sqrt((delta.pow(2).sum() / n - SILOG_LAMBDA * mean.pow(2)).clamp_min(1e-12))
    grad = _grad_term(delta, mask)
    return {"loss": l1 + silog + GRAD_WEIGHT * grad, "l1": l1, "silog": silog, "grad": grad}
