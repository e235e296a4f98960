"""The cloud points between the pads of many grasps at several depths, each point listed once.

A grasp tried at several depths ``d`` (the grasp fit's step 2) has a closing region at full
opening for each (:func:`~simbench.geometry.gripper.closing_region`):

    x ∈ [d − pad_length, d],   |y| ≤ max_opening / 2,   |z| ≤ pad_width / 2   (grasp frame).

Regions at nearby depths overlap: 1 cm shallower, 25 of the 35 mm are the same.
:class:`ClosingPoints` keeps, per pose, the points of one listed range of ``x`` and, when asked
for a depth outside it, lists only the slab that is missing
(:func:`~simbench.geometry.box_query.box_points`). :meth:`ClosingPoints.extent` then answers
:func:`~simbench.geometry.gripper.closing_extent` by testing the listed ``x`` alone. The
coordinates ``Rᵀ(p − t)`` of a (pose, point) pair do not depend on the box, and the ``y``/``z``
bounds are the same floats, so the answer is bit-identical to listing each depth's region anew.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.geometry.box_query import box_points, reduce_rows
from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry

__all__ = ["ClosingPoints"]

FloatArray = NDArray[np.float64]

# A listed slab reaches this much (m) past its x range, so that a point on a depth's bound,
# whatever the rounding, is listed (twice at most: min and max do not mind).
_SLACK = 1e-9


class _Slab:
    """The listed points of one :func:`box_points` call, sorted by pose: ``x``, ``y`` and each
    pose's ``count`` and ``start`` in them."""

    def __init__(self, pose: NDArray[np.intp], rel: FloatArray, n_poses: int) -> None:
        # numpy's stable sort is a radix sort for 16-bit keys: 8× faster than on int64 here.
        key = pose.astype(np.uint16) if n_poses <= 1 << 16 else pose
        order = np.argsort(key, kind="stable")
        self.x, self.y = rel[order, 0], rel[order, 1]
        self.count = np.bincount(pose, minlength=n_poses)
        self.start = np.cumsum(self.count) - self.count


class ClosingPoints:
    """Points in the closing regions at full opening of world ``poses`` ``(N, 4, 4)`` over the
    world ``cloud`` and its k-d ``tree``, listed as depths are asked for."""

    def __init__(self, cloud: FloatArray, tree: cKDTree, poses: FloatArray,
                 geometry: GripperGeometry = DEFAULT_GEOMETRY) -> None:
        self.cloud, self.tree, self.poses, self.geometry = cloud, tree, poses, geometry
        n = len(poses)
        self._lo, self._hi = np.full(n, np.inf), np.full(n, -np.inf)  # listed x range per pose
        self._slabs: list[_Slab] = []

    def _list(self, ids: NDArray[np.intp], x_lo: FloatArray, x_hi: FloatArray) -> None:
        """List the points with ``x ∈ [x_lo, x_hi]`` (± slack) in the regions of poses ``ids``."""
        if ids.size == 0 or len(self.cloud) == 0:
            return
        g, k = self.geometry, ids.size
        x_lo, x_hi = x_lo - _SLACK, x_hi + _SLACK
        # The y and z bounds are closing_region's at max_opening, the same floats.
        centres = np.stack([(x_lo + x_hi) / 2, np.zeros(k), np.zeros(k)], -1)
        half = np.stack([(x_hi - x_lo) / 2, np.full(k, g.max_opening) / 2, np.full(k, g.pad_width / 2)], -1)
        grasp, rel = box_points(self.cloud, self.poses[ids], centres, half, self.tree)
        self._slabs.append(_Slab(ids[grasp], rel, len(self.poses)))

    def _cover(self, ids: NDArray[np.intp], x_lo: FloatArray, x_hi: FloatArray) -> None:
        """Extend each pose's listed range to hold ``[x_lo, x_hi]``: list only what is missing."""
        want_lo, want_hi = np.full(len(self.poses), np.inf), np.full(len(self.poses), -np.inf)
        np.minimum.at(want_lo, ids, x_lo)
        np.maximum.at(want_hi, ids, x_hi)
        asked = np.isfinite(want_lo)
        new = np.flatnonzero(asked & np.isinf(self._lo))
        self._list(new, want_lo[new], want_hi[new])
        self._lo[new], self._hi[new] = want_lo[new], want_hi[new]
        below = np.flatnonzero(asked & (want_lo < self._lo))
        self._list(below, want_lo[below], self._lo[below])
        self._lo[below] = want_lo[below]
        above = np.flatnonzero(asked & (want_hi > self._hi))
        self._list(above, self._hi[above], want_hi[above])
        self._hi[above] = want_hi[above]

    def extent(self, ids: NDArray[np.intp], depths: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(K,)`` lowest and highest ``y`` of the points between the pads of poses ``ids``
        at ``depths``, NaN where there are none: what
        :func:`~simbench.geometry.gripper.closing_extent` returns for them."""
        g, k = self.geometry, len(ids)
        depths = np.asarray(depths, dtype=np.float64)
        centre = depths - g.pad_length / 2  # closing_region's x centre and half extent
        self._cover(ids, depths - g.pad_length, depths)
        owners, ys = [], []
        for slab in self._slabs:
            count = slab.count[ids]
            owner = np.repeat(np.arange(k), count)
            # Rows of each owner's points: its pose's start, plus 0, 1, … count − 1.
            rows = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count - slab.start[ids], count)
            inside = np.abs(slab.x[rows] - centre[owner]) <= g.pad_length / 2
            owners.append(owner[inside])
            ys.append(slab.y[rows[inside]])
        owner, y = np.concatenate(owners), np.concatenate(ys)
        return (reduce_rows(np.minimum, owner, y, k, np.nan),
                reduce_rows(np.maximum, owner, y, k, np.nan))
