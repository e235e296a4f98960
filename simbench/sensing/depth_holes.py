"""Missing depth as possible matter: fill small holes with the nearest surrounding depth.

A depth camera reports no depth (0) where it could not match — on glass most of all (35 % of
a transparent object's pixels in :mod:`simbench.sensing.noise_transparent`; ClearGrasp,
Sajjan et al. 2020), at specular highlights and in stereo shadows beside edges. A collision
check on the valid points alone treats those pixels as empty space, so a finger planned
through the unseen glass looks free. :func:`fill_holes` gives each hole pixel the depth
nearest to the camera among the valid pixels around it — the conservative guess that the
hole holds the foreground surface next to it (a grey-scale erosion restricted to holes):

    d_{k+1}(p) = d_k(p)                       if d_k(p) > 0
               = min_{q ∈ N₃ₓ₃(p), d_k(q)>0} d_k(q)   otherwise,

iterated ``max_px`` times, so a hole is closed from its rim inwards up to ``max_px`` pixels
deep; wider missing regions (out of range, a wall of glass) keep their centre missing.
"""
from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["fill_holes"]


def fill_holes(depth: NDArray[np.floating], max_px: int) -> NDArray[np.float32]:
    """``depth`` (H, W; 0/NaN = missing) with holes filled up to ``max_px`` pixels from a rim."""
    d = np.asarray(depth, dtype=np.float32)
    if d.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {d.shape}")
    if max_px < 0:
        raise ValueError(f"max_px must be >= 0, got {max_px}")
    far = np.float32(np.inf)
    cur = np.where(np.isfinite(d) & (d > 0), d, far)
    kernel = np.ones((3, 3), np.uint8)
    for _ in range(max_px):
        hole = cur == far
        if not hole.any():
            break
        # cv2.erode is the 3×3 minimum; inf (missing) never wins against a valid neighbour.
        cur = np.where(hole, cv2.erode(cur, kernel, borderType=cv2.BORDER_REPLICATE), cur)
    return np.where(cur == far, 0.0, cur).astype(np.float32)

