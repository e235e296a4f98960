"""Stand-in obstacle points for glass instances, whose depth is mostly missing or wrong.

On glass the sensor returns holes or the table behind it (docs/conventions.md), so the
observed cloud has almost nothing where a glass object stands and a collision check against
it lets the fingers through the glass. For every glass instance of the segmentation (ours;
Yin et al. have opaque parts only) this module fills the instance's image mask with a
*column*: along the ray of every ``step``-th mask pixel, points at heights
``dz, 2·dz, …, top`` above the table (the point at height ``h`` on the ray ``s·K⁻¹[u, v, 1]`` has ``s = (h − d)/(n·r)`` for the
table plane ``n·p + d``), where ``top`` is the 95th percentile height of the instance's
valid points above the table, or ``default_top`` (80 mm) without any. Rays through the
silhouette reach the table beyond the object's foot, so the column over-covers: it is a
conservative obstacle. The points at ``top`` also give the glass object's width to the
grasp construction (the true surface readings are sparse).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from simbench.detectors.hudr.segmentation import Segmentation

__all__ = ["glass_columns"]

FloatArray = NDArray[np.float64]


def glass_columns(seg: Segmentation, K: FloatArray, above: NDArray[np.bool_],
                  step: int = 3, dz: float = 0.01,
                  default_top: float = 0.08) -> tuple[FloatArray, dict[int, FloatArray]]:
    """Column points ``(N, 3)`` (camera frame) of all glass instances, and per instance its
    top layer (the points at height ``top``)."""
    n, d = seg.table_normal, seg.table_offset
    cols: list[FloatArray] = []
    tops: dict[int, FloatArray] = {}
    for i in np.flatnonzero(seg.glass):
        m = seg.labels == i
        v, u = np.nonzero(m[::step, ::step])
        if v.size == 0:
            continue
        v, u = v * step, u * step
        hs = seg.heights[m & above]
        top = float(np.percentile(hs, 95)) if hs.size >= 5 else default_top
        rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones(u.size)], 1)
        nr = rays @ n
        ok = nr < -1e-6                      # rays that go down toward the table
        rays, nr = rays[ok], nr[ok]
        levels = np.append(np.arange(dz, top, dz), top)
        s = (levels[:, None] - d) / nr[None, :]                    # (L, R) ray parameters
        pts = (s[..., None] * rays[None]).reshape(-1, 3)
        cols.append(pts)
        tops[int(i)] = (s[-1][:, None] * rays)
    if not cols:
        return np.zeros((0, 3)), tops
    return np.concatenate(cols), tops
