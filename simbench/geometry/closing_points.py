"""The cloud points between the pads of many grasps over a range of depths, listed once.

A grasp tried at several depths ``d`` (the grasp fit's step 2) has a closing region at full
opening for each (:func:`~simbench.geometry.gripper.closing_region`):

    x ∈ [d − pad_length, d],   |y| ≤ max_opening / 2,   |z| ≤ pad_width / 2   (grasp frame).

For depths in ``[d_lo, d_hi]`` these regions lie in one box, ``x ∈ [d_lo − pad_length, d_hi]``
with the same ``y`` and ``z``: :class:`ClosingPoints` lists the cloud points of that box once
per pose (:func:`~simbench.geometry.box_query.box_points`), sorted by pose, and
:meth:`ClosingPoints.extent` then answers :func:`~simbench.geometry.gripper.closing_extent`
at any depth in the range by testing the listed ``x`` alone. The coordinates ``Rᵀ(p − t)`` of
a (pose, point) pair do not depend on the box, and the ``y``/``z`` bounds are the same
floats, so the answer is bit-identical to listing each depth's region anew.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.geometry.box_query import box_points, reduce_rows
from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry

__all__ = ["ClosingPoints"]

FloatArray = NDArray[np.float64]

# The listing box reaches this much (m) past the range in x, so that a point on a depth's
# x bound, whatever the rounding, is listed.
_SLACK = 1e-9


class ClosingPoints:
    """Points in the closing regions at full opening of poses ``(N, 4, 4)`` (world) for every
    depth in ``[d_lo, d_hi]`` ``(N,)``, over the world ``cloud`` and its k-d ``tree``."""

    def __init__(self, cloud: FloatArray, tree: cKDTree, poses: FloatArray, d_lo: FloatArray,
                 d_hi: FloatArray, geometry: GripperGeometry = DEFAULT_GEOMETRY) -> None:
        g = self.geometry = geometry
        n = len(poses)
        x_lo = np.asarray(d_lo, dtype=np.float64) - g.pad_length - _SLACK
        x_hi = np.asarray(d_hi, dtype=np.float64) + _SLACK
        # The y and z bounds are closing_region's at max_opening, the same floats.
        centres = np.stack([(x_lo + x_hi) / 2, np.zeros(n), np.zeros(n)], -1)
        half = np.stack([(x_hi - x_lo) / 2, np.full(n, g.max_opening) / 2,
                         np.full(n, g.pad_width / 2)], -1)
        grasp, rel = box_points(cloud, poses, centres, half, tree) if n and len(cloud) else (
            np.zeros(0, dtype=np.intp), np.zeros((0, 3)))
        order = np.argsort(grasp, kind="stable")
        self._x, self._y = rel[order, 0], rel[order, 1]
        self._count = np.bincount(grasp, minlength=n)
        self._start = np.cumsum(self._count) - self._count

    def extent(self, ids: NDArray[np.intp], depths: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(K,)`` lowest and highest ``y`` of the points between the pads of poses ``ids``
        at ``depths`` (each within its pose's range), NaN where there are none: what
        :func:`~simbench.geometry.gripper.closing_extent` returns for them."""
        k = len(ids)
        count = self._count[ids]
        owner = np.repeat(np.arange(k), count)
        # Position of each owner's listed points: its pose's start, plus 0, 1, … count − 1.
        first_row = np.cumsum(count) - count
        rows = np.arange(int(count.sum())) - np.repeat(first_row - self._start[ids], count)
        g = self.geometry
        centre = np.asarray(depths, dtype=np.float64) - g.pad_length / 2  # closing_region's x
        inside = np.abs(self._x[rows] - centre[owner]) <= g.pad_length / 2
        owner, y = owner[inside], self._y[rows[inside]]
        return (reduce_rows(np.minimum, owner, y, k, np.nan),
                reduce_rows(np.maximum, owner, y, k, np.nan))
