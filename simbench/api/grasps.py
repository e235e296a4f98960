"""Grasp sets in graspnetAPI ``GraspGroup`` layout, frame conversions and validation.

One grasp is one row of 17 float64 (graspnetAPI order)::

    [score, width, height, depth, R00 R01 R02 R10 R11 R12 R20 R21 R22, tx ty tz, object_id]

expressed in the camera frame (OpenCV: x right, y down, z forward). ``R`` (row-major) maps
gripper-frame vectors to camera-frame vectors; its columns are the gripper axes:

- ``x_g`` approach direction, ``y_g`` closing (finger-to-finger) direction, ``z_g = x_g × y_g``;
- ``t`` is the grasp centre; the fingertips reach ``t + depth·x_g``;
- ``width`` is the finger opening in metres, ``height`` the finger thickness along ``z_g``.

This module is pure numpy: no MuJoCo, no graspnetAPI import. ``numpy.save`` of
:attr:`GraspSet.array` is exactly what ``graspnetAPI.GraspGroup.from_npy`` loads.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "GRASP_COLUMNS",
    "COLUMN_NAMES",
    "GraspSet",
    "InvalidGraspError",
    "grasp_to_tcp",
    "tcp_to_grasp",
    "flip_about_approach",
    "pose_matrix",
]

FloatArray = NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]

GRASP_COLUMNS = 17
SCORE, WIDTH, HEIGHT, DEPTH = 0, 1, 2, 3
ROTATION = slice(4, 13)
TRANSLATION = slice(13, 16)
OBJECT_ID = 16
COLUMN_NAMES: tuple[str, ...] = (
    ("score", "width", "height", "depth")
    + tuple(f"R{i}{j}" for i in range(3) for j in range(3))
    + ("tx", "ty", "tz", "object_id")
)

ORTHONORMAL_TOL = 1e-4
"""Largest accepted Frobenius norm ``‖RᵀR − I‖``; also the tolerance on ``det R = +1``."""
WIDTH_TOL = 1e-6
"""Slack in metres on the width bounds ``[0, max_width]`` and on ``depth >= 0``."""


class InvalidGraspError(ValueError):
    """A grasp array breaks the :class:`GraspSet` contract; the message names row and reason."""


def _first_rows(mask: NDArray[np.bool_]) -> tuple[int, str]:
    """Index of the first True row and a suffix counting the others."""
    rows = np.flatnonzero(mask)
    more = f" (and {rows.size - 1} more rows)" if rows.size > 1 else ""
    return int(rows[0]), more


class GraspSet:
    """An immutable set of N grasps, stored as an ``(N, 17)`` float64 array (camera frame).

    Construct with :meth:`empty`, :meth:`from_array`, :meth:`from_components`, :meth:`load`
    or :meth:`coerce`. The constructors do not check the contents: untrusted arrays (a
    detector's output) are checked by :meth:`validate`, which the harness calls; the
    accessors assume a valid ``(N, 17)`` shape. Accessors return new arrays.
    """

    __slots__ = ("_array",)

    def __init__(self, array: ArrayLike) -> None:
        try:
            a = np.array(array, dtype=np.float64, order="C", copy=True)
        except (TypeError, ValueError) as exc:
            raise InvalidGraspError(f"grasp array is not numeric: {exc}") from None
        a.flags.writeable = False
        self._array: FloatArray = a

    # ----------------------------------------------------------------- constructors
    @classmethod
    def empty(cls) -> GraspSet:
        """A set with no grasps, shape ``(0, 17)``."""
        return cls(np.zeros((0, GRASP_COLUMNS)))

    @classmethod
    def from_array(cls, array: ArrayLike) -> GraspSet:
        """Wrap (a float64 copy of) a raw ``(N, 17)`` GraspGroup array."""
        return cls(array)

    @classmethod
    def from_components(
        cls,
        scores: ArrayLike,
        widths: ArrayLike,
        R: ArrayLike,
        t: ArrayLike,
        depths: ArrayLike = 0.02,
        heights: ArrayLike = 0.02,
        object_ids: ArrayLike = -1,
    ) -> GraspSet:
        """Build from per-grasp parts; scalars broadcast to N = ``len(R)``.

        ``R`` is ``(N, 3, 3)`` (columns approach, closing, x × y) and ``t`` is ``(N, 3)``,
        both in the camera frame. Defaults follow graspnetAPI (height = depth = 0.02 m).
        """
        rot = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
        n = rot.shape[0]
        trans = np.asarray(t, dtype=np.float64).reshape(n, 3)
        a = np.empty((n, GRASP_COLUMNS))
        for col, value in ((SCORE, scores), (WIDTH, widths), (HEIGHT, heights),
                           (DEPTH, depths), (OBJECT_ID, object_ids)):
            a[:, col] = np.broadcast_to(np.asarray(value, dtype=np.float64), (n,))
        a[:, ROTATION] = rot.reshape(n, 9)
        a[:, TRANSLATION] = trans
        return cls(a)

    @classmethod
    def coerce(cls, obj: Any) -> GraspSet:
        """Accept a GraspSet, an array, or anything with ``grasp_group_array`` (GraspGroup)."""
        if isinstance(obj, GraspSet):
            return obj
        if hasattr(obj, "grasp_group_array"):
            return cls(obj.grasp_group_array)
        if obj is None:
            raise InvalidGraspError("detector returned None, expected a GraspSet")
        return cls(obj)

    @classmethod
    def concatenate(cls, sets: Iterable[GraspSet]) -> GraspSet:
        """Stack several sets row-wise (order kept)."""
        arrays = [s._array for s in sets]
        return cls(np.concatenate(arrays, axis=0)) if arrays else cls.empty()

    @classmethod
    def load(cls, path: PathLike) -> GraspSet:
        """Load a ``.npy`` written by :meth:`save` or graspnetAPI ``GraspGroup.save_npy``."""
        a = np.load(path, allow_pickle=False)
        gs = cls(a)
        gs._check_shape()
        return gs

    def save(self, path: PathLike) -> None:
        """``numpy.save`` the raw ``(N, 17)`` float64 array (``.npy`` appended if missing)."""
        np.save(path, self._array, allow_pickle=False)

    # ----------------------------------------------------------------- accessors
    @property
    def array(self) -> FloatArray:
        """The raw ``(N, 17)`` array (read-only view)."""
        return self._array

    @property
    def scores(self) -> FloatArray:
        """``(N,)`` detector confidence; higher is better."""
        return self._array[:, SCORE].copy()

    @property
    def widths(self) -> FloatArray:
        """``(N,)`` gripper opening in metres."""
        return self._array[:, WIDTH].copy()

    @property
    def heights(self) -> FloatArray:
        """``(N,)`` finger height in metres."""
        return self._array[:, HEIGHT].copy()

    @property
    def depths(self) -> FloatArray:
        """``(N,)`` distance from ``t`` to the fingertips along the approach axis (m)."""
        return self._array[:, DEPTH].copy()

    @property
    def rotations(self) -> FloatArray:
        """``(N, 3, 3)`` camera-from-gripper rotations (columns: approach, closing, x × y)."""
        return self._array[:, ROTATION].reshape(-1, 3, 3).copy()

    @property
    def translations(self) -> FloatArray:
        """``(N, 3)`` grasp centres in the camera frame (m)."""
        return self._array[:, TRANSLATION].copy()

    @property
    def object_ids(self) -> NDArray[np.int64]:
        """``(N,)`` object id each grasp targets, −1 when unknown."""
        return np.rint(self._array[:, OBJECT_ID]).astype(np.int64)

    def poses(self) -> FloatArray:
        """``(N, 4, 4)`` homogeneous camera-from-gripper transforms ``cam_T_grasp``."""
        return pose_matrix(self.rotations, self.translations)

    def to_world(self, world_T_cam: ArrayLike) -> FloatArray:
        """``(N, 4, 4)`` grasp poses in the world: ``world_T_grasp = world_T_cam · cam_T_grasp``."""
        w = np.asarray(world_T_cam, dtype=np.float64).reshape(4, 4)
        return np.einsum("ij,njk->nik", w, self.poses())

    def sort_by_score(self, descending: bool = True) -> GraspSet:
        """A new set ordered by score (stable: ties keep their original order)."""
        key = -self._array[:, SCORE] if descending else self._array[:, SCORE]
        return GraspSet(self._array[np.argsort(key, kind="stable")])

    def __len__(self) -> int:
        return int(self._array.shape[0]) if self._array.ndim >= 1 else 0

    def __getitem__(self, index: int | slice | Sequence[int] | NDArray[Any]) -> GraspSet:
        """Rows as a new GraspSet; an integer gives a one-row set (the shape stays 2-D)."""
        if isinstance(index, (int, np.integer)):
            n, i = len(self), int(index)
            if not -n <= i < n:
                raise IndexError(f"grasp index {i} out of range for {n} grasps")
            index = slice(i % n, i % n + 1)
        return GraspSet(self._array[index])

    def __repr__(self) -> str:
        return f"GraspSet(n={len(self)})"

    # ----------------------------------------------------------------- validation
    def _check_shape(self) -> None:
        a = self._array
        if a.ndim != 2 or a.shape[1] != GRASP_COLUMNS:
            raise InvalidGraspError(
                f"grasp array must have shape (N, {GRASP_COLUMNS}), got {a.shape}")

    def validate(self, max_width: float = 0.085) -> GraspSet:
        """Check the contract and return ``self``; raise :class:`InvalidGraspError` otherwise.

        Checks, in order, reporting the first failing row: shape ``(N, 17)``; all values
        finite; ``‖RᵀR − I‖_F <= 1e-4``; ``|det R − 1| <= 1e-4``; ``0 <= width <= max_width``
        and ``depth >= 0`` and ``height >= 0`` (each with 1e-6 m slack).
        """
        self._check_shape()
        a = self._array
        if a.shape[0] == 0:
            return self
        finite = np.isfinite(a)
        if not finite.all():
            row, more = _first_rows(np.asarray(~finite.all(axis=1)))
            col = int(np.flatnonzero(~finite[row])[0])
            raise InvalidGraspError(
                f"grasp row {row}: non-finite {COLUMN_NAMES[col]} = {a[row, col]}{more}")
        rot = a[:, ROTATION].reshape(-1, 3, 3)
        err = np.linalg.norm(np.swapaxes(rot, 1, 2) @ rot - np.eye(3), axis=(1, 2))
        if (bad := err > ORTHONORMAL_TOL).any():
            row, more = _first_rows(bad)
            raise InvalidGraspError(
                f"grasp row {row}: rotation not orthonormal (|R^T R - I| = {err[row]:.3g}){more}")
        det = np.linalg.det(rot)
        if (bad := np.abs(det - 1.0) > ORTHONORMAL_TOL).any():
            row, more = _first_rows(bad)
            raise InvalidGraspError(
                f"grasp row {row}: rotation det = {det[row]:+.4f}, need +1 (right-handed){more}")
        w = a[:, WIDTH]
        if (bad := (w < -WIDTH_TOL) | (w > max_width + WIDTH_TOL)).any():
            row, more = _first_rows(bad)
            raise InvalidGraspError(
                f"grasp row {row}: width {w[row]:.4f} m outside [0, {max_width:.4f}]{more}")
        for col, name in ((DEPTH, "depth"), (HEIGHT, "height")):
            if (bad := a[:, col] < -WIDTH_TOL).any():
                row, more = _first_rows(bad)
                raise InvalidGraspError(
                    f"grasp row {row}: negative {name} {a[row, col]:.4f} m{more}")
        return self


# --------------------------------------------------------------------- pose helpers
def pose_matrix(R: ArrayLike, t: ArrayLike) -> FloatArray:
    """Homogeneous transform(s) ``[[R, t], [0, 1]]`` from ``(..., 3, 3)`` and ``(..., 3)``."""
    rot = np.asarray(R, dtype=np.float64)
    trans = np.asarray(t, dtype=np.float64)
    out = np.zeros(rot.shape[:-2] + (4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = trans
    out[..., 3, 3] = 1.0
    return out


def _as_poses(T: ArrayLike) -> FloatArray:
    a = np.asarray(T, dtype=np.float64)
    if a.shape[-2:] != (4, 4):
        raise ValueError(f"expected pose(s) of shape (..., 4, 4), got {a.shape}")
    return a


def grasp_to_tcp(grasp_pose_world: ArrayLike, depth: ArrayLike, pad_length: float) -> FloatArray:
    """2F-85 TCP pose(s) from grasp pose(s); both world-from-frame ``(..., 4, 4)``.

    The robot's ``tcp`` site frame has z = approach, y = closing, x = y × z, and sits at the
    pad centre (midway between the pads, halfway along them). With grasp axes
    ``(x_g, y_g, z_g)`` and centre ``t``::

        R_tcp = [ -z_g | y_g | x_g ]            (columns)
        p_tcp = t + (depth - pad_length / 2) · x_g

    so the pads' front edges (the fingertips) reach ``p_tcp + (pad_length/2)·z_tcp =
    t + depth·x_g``; ``det R_tcp = +1`` whenever ``det R_g = +1``. ``pad_length`` is the pad
    extent along the approach axis (``simbench.world.robot.PAD_LENGTH`` for the bundled model).
    """
    g = _as_poses(grasp_pose_world)
    x, y, z = g[..., :3, 0], g[..., :3, 1], g[..., :3, 2]
    offset = np.asarray(depth, dtype=np.float64) - 0.5 * pad_length
    rot = np.stack([-z, y, x], axis=-1)
    pos = g[..., :3, 3] + offset[..., None] * x
    return pose_matrix(rot, pos)


def tcp_to_grasp(tcp_pose_world: ArrayLike, depth: ArrayLike, pad_length: float) -> FloatArray:
    """Inverse of :func:`grasp_to_tcp`.

    ``x_g = z_tcp``, ``y_g = y_tcp``, ``z_g = −x_tcp`` and
    ``t = p_tcp − (depth − pad_length/2)·z_tcp``.
    """
    c = _as_poses(tcp_pose_world)
    xt, yt, zt = c[..., :3, 0], c[..., :3, 1], c[..., :3, 2]
    offset = np.asarray(depth, dtype=np.float64) - 0.5 * pad_length
    rot = np.stack([zt, yt, -xt], axis=-1)
    pos = c[..., :3, 3] - offset[..., None] * zt
    return pose_matrix(rot, pos)


_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])


def flip_about_approach(grasp_pose: ArrayLike) -> FloatArray:
    """The same two-finger grasp rotated 180° about its approach axis: ``T · diag(1, −1, −1, 1)``.

    The pads swap places (``y_g → −y_g``, ``z_g → −z_g``) and contact the same points, so
    IK may use whichever of the two is easier to reach. Works on ``(..., 4, 4)``; in the TCP
    frame the same flip is ``T_tcp · diag(−1, −1, 1, 1)``.
    """
    return _as_poses(grasp_pose) @ _FLIP
