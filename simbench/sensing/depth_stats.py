"""Measured depth-error statistics per material, for validating and reporting noise models.

For a group of pixels G with valid clean depth, with ``e = noisy − clean``:

- ``invalid_frac`` = |{noisy = 0}| / |G|
- ``off_frac`` = |{noisy > 0, |e| > τ}| / |G|  (τ = ``off_threshold_m``, 1 cm by default)
- ``bad_frac`` = invalid_frac + off_frac
- ``rms_m`` = sqrt(mean e²) over valid inliers (|e| ≤ τ) at least ``edge_margin_px`` from any
  depth discontinuity or segmentation boundary: the axial noise of flat interiors, to compare
  with ``z² σ_d / (f b)``; ``mean_depth_m`` is their mean clean depth.
"""
from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.sensing.noise_opaque import edge_band

__all__ = ["depth_error_stats", "interior_mask"]


def interior_mask(clean: NDArray[np.floating], segmentation: NDArray[np.integer],
                  margin_px: int = 3, edge_threshold_m: float = 0.01) -> NDArray[np.bool_]:
    """Valid pixels at least ``margin_px`` away from depth edges and label boundaries."""
    z = np.asarray(clean, dtype=np.float32)
    seg = np.asarray(segmentation, dtype=np.int32)
    edges, _, _ = edge_band(z, edge_threshold_m)
    k3 = np.ones((3, 3), np.uint8)
    segf = seg.astype(np.float32)
    boundary = cv2.dilate(segf, k3) != cv2.erode(segf, k3)
    bad = (edges | boundary | ~(z > 0)).astype(np.uint8)
    if margin_px > 0:
        bad = cv2.dilate(bad, np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8))
    return bad == 0


def _group_stats(noisy: NDArray[np.float64], clean: NDArray[np.float64], group: NDArray[np.bool_],
                 interior: NDArray[np.bool_], tau: float) -> dict[str, float]:
    g = group & (clean > 0)
    n = int(g.sum())
    if n == 0:
        return {"pixels": 0.0, "invalid_frac": float("nan"), "off_frac": float("nan"),
                "bad_frac": float("nan"), "rms_m": float("nan"), "mean_depth_m": float("nan")}
    valid = noisy > 0
    err = noisy - clean
    off = valid & (np.abs(err) > tau)
    inl = g & interior & valid & ~off
    rms = float(np.sqrt(np.mean(err[inl] ** 2))) if inl.any() else float("nan")
    return {
        "pixels": float(n),
        "invalid_frac": float(np.mean(~valid[g])),
        "off_frac": float(np.mean(off[g])),
        "bad_frac": float(np.mean((~valid | off)[g])),
        "rms_m": rms,
        "mean_depth_m": float(np.mean(clean[inl])) if inl.any() else float("nan"),
    }


def depth_error_stats(noisy: NDArray[np.floating], clean: NDArray[np.floating],
                      seg: NDArray[np.integer], object_kinds: Sequence[str],
                      off_threshold_m: float = 0.01, edge_margin_px: int = 3
                      ) -> dict[str, dict[str, float]]:
    """Statistics per material kind present in ``object_kinds`` and for ``background``
    (pixels of no object: table, bin, robot). Keys as in the module docstring."""
    noisy64 = np.asarray(noisy, dtype=np.float64)
    clean64 = np.asarray(clean, dtype=np.float64)
    seg = np.asarray(seg)
    if noisy64.shape != clean64.shape or seg.shape != clean64.shape:
        raise ValueError(f"shapes differ: noisy {noisy64.shape}, clean {clean64.shape}, seg {seg.shape}")
    interior = interior_mask(clean64, seg, edge_margin_px)
    kinds = np.asarray(list(object_kinds) + ["background"], dtype=object)
    if seg.size and seg.max() >= len(object_kinds):
        raise ValueError(f"segmentation label {seg.max()} but {len(object_kinds)} object kinds")
    pixel_kind = kinds[seg]  # seg == -1 picks the trailing "background"
    out: dict[str, dict[str, float]] = {}
    for kind in dict.fromkeys(list(object_kinds) + ["background"]):
        out[kind] = _group_stats(noisy64, clean64, pixel_kind == kind, interior, off_threshold_m)
    return out
