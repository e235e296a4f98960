"""The contact silhouette of a parallel-jaw grasp: a friction-cone test on the observed cloud.

A pad presses on an object where the object's outline meets it. Seen along the approach
axis, a pad's contact is a line across the pad's width (``z``); if the outline there runs
obliquely to the pad, the contact normal leans away from the closing axis by the outline's
angle ``φ``, and the grip holds only while ``tan φ ≤ μ`` (the friction cone; antipodal
grasps, Nguyen 1988). A pad closing on a chord of a round rim (the `slipped` vertical grasps
on vessels of the closed loop, ``results/outline/``) meets the outline at large ``φ``; one
closing across a diameter, or on a flat face, at ``φ ≈ 0``.

In the grasp frame (x approach, y closing, z = x × y; fingertips at ``x = depth``,
docs/conventions.md) take the observed points of the slab

    x ∈ [depth − pad_length − above, depth],   |y| ≤ width / 2,   |z| ≤ pad_width / 2,

the pad's reach along the approach plus ``above`` (the object's top edge often lies just
above the pads' upper edge). Cut the slab's ``z`` into four bins across the pad; the +y
pad's outline is the largest ``y`` of each bin, the −y pad's the least. ``φ`` of each pad is
``atan |dy/dz|`` of a least-squares line through its outline points (bin centres), NaN with
fewer than two bins occupied.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from simbench.geometry.box_query import box_points, reduce_rows
from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry

__all__ = ["outline_angles"]

FloatArray = NDArray[np.float64]
BINS = 4


def _slope_angle(ext: FloatArray, zc: FloatArray) -> FloatArray:
    """``atan |slope|`` of the least-squares line ``y(z)`` through the finite entries of ``ext`` (C, BINS)."""
    w = np.isfinite(ext)
    n = w.sum(-1)
    zm = np.where(w, zc, 0.0).sum(-1) / np.maximum(n, 1)
    ym = np.where(w, ext, 0.0).sum(-1) / np.maximum(n, 1)
    dz = np.where(w, zc - zm[:, None], 0.0)
    dy = np.where(w, ext - ym[:, None], 0.0)
    slope = (dz * dy).sum(-1) / np.maximum((dz**2).sum(-1), 1e-12)
    return np.where(n >= 2, np.arctan(np.abs(slope)), np.nan)


def outline_angles(points_world: ArrayLike, grasp_poses_world: ArrayLike, widths: ArrayLike,
                   depths: ArrayLike, above: float = 0.02,
                   geometry: GripperGeometry = DEFAULT_GEOMETRY,
                   tree: cKDTree | None = None) -> FloatArray:
    """``(N, 2)`` outline angle ``φ`` (rad) at the +y and the −y pad of each grasp (module doc)."""
    P = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    T = np.asarray(grasp_poses_world, dtype=np.float64).reshape(-1, 4, 4)
    n = T.shape[0]
    out = np.full((n, 2), np.nan)
    if n == 0 or len(P) == 0:
        return out
    g = geometry
    w = np.broadcast_to(np.asarray(widths, dtype=np.float64), (n,))
    d = np.broadcast_to(np.asarray(depths, dtype=np.float64), (n,))
    x_lo = d - g.pad_length - above
    centres = np.stack([(x_lo + d) / 2, np.zeros(n), np.zeros(n)], -1)
    half = np.stack([(d - x_lo) / 2, w / 2, np.full(n, g.pad_width / 2)], -1)
    grasp, rel = box_points(P, T, centres, half, tree if tree is not None else cKDTree(P))
    bin_w = g.pad_width / BINS
    b = np.clip(np.floor((rel[:, 2] + g.pad_width / 2) / bin_w), 0, BINS - 1).astype(np.intp)
    key, y = grasp * BINS + b, rel[:, 1]
    zc = -g.pad_width / 2 + bin_w * (np.arange(BINS) + 0.5)
    for side, (ufunc, empty) in enumerate(((np.maximum, -np.inf), (np.minimum, np.inf))):
        ext = reduce_rows(ufunc, key, y, n * BINS, empty).reshape(n, BINS)
        out[:, side] = _slope_angle(ext, zc)  # empty bins are ±inf: not finite
    return out
