"""Box model of the Robotiq 2F-85 for grasp collision checks (pure numpy + scipy, no MuJoCo).

Everything is expressed in the GraspNet grasp frame (docs/conventions.md): x approach, y closing,
z = x × y, grasp centre ``t`` at the origin, fingertips at ``x = depth``. Writing
``u = x − depth`` (u ≤ 0 behind the fingertips) and ``o = min(width + clearance, max_opening)``
for the pre-shaped opening (the executor opens to width + 0.02 before approaching), the
gripper is a union of boxes, in the spirit of GraspNet's gripper model (Fang et al. 2020,
finger boxes + palm box) but sized from ``simbench/assets/robot/panda_2f85.xml``:

- two fingers   u ∈ [−finger_length, 0],  |y| ∈ [o/2, o/2 + finger_thickness],
                |z| ≤ finger_width/2   (pad 8 mm + finger link 12 mm thick, 25 mm wide);
- palm          u ∈ [−palm_offset − palm_length, −palm_offset], |y| ≤ palm_width/2,
                |z| ≤ palm_thickness/2 (the palm plate and the lower housing, boxed);
- camera        u ∈ [−camera_back − camera_length, −camera_back], |y| ≤ camera_width/2,
                z ∈ camera_z ± camera_thickness/2 (D435i beside the housing, at −z);

and the *closing region* (where the object must be: GraspNet AP counts empty grasps as
failures, docs/evaluation.md)
u ∈ [−pad_length, 0], |y| ≤ width/2, |z| ≤ pad_width/2.

The approach is a straight line along +x (the executor comes from a pre-grasp point 0.10 m
back on the approach axis), so the swept volume of a box over the last ``sweep`` metres is
the same box extended by ``sweep`` toward −x (exact for a translation along a box axis).

The point-in-box queries are :mod:`simbench.geometry.box_query`'s (exact).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from simbench.geometry.box_query import box_points, first_hits, points_in_boxes, reduce_rows

__all__ = [
    "DEFAULT_GEOMETRY",
    "GripperGeometry",
    "box_corners_world",
    "closing_region",
    "FREE",
    "TABLE",
    "collision_free",
    "collision_points",
    "closing_extent",
    "enclosing_widths",
    "gripper_boxes",
    "lowest_fingertip_z",
    "points_between_fingers",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GripperGeometry:
    """2F-85 dimensions in metres (defaults from ``simbench/assets/robot/panda_2f85.xml``).

    The MJCF measures along the hand's z (approach) from the flange: fingertips at 0.150,
    pads 0.115–0.150 (so ``pad_length`` 0.035), finger links 0.080–0.150, palm plate
    0.075–0.085 (0.044 × 0.100), housing cylinder r = 0.0375 over 0.013–0.075, camera box
    0.0225–0.0475 centred 0.065 off-axis on the hand's +x, which is the grasp frame's −z.
    """

    max_opening: float = 0.085     # 2F-85 stroke
    pad_length: float = 0.035      # pad extent along the approach axis
    pad_width: float = 0.022       # pad extent along z_g
    finger_thickness: float = 0.020  # pad face -> outer face of the finger link (8 + 12 mm)
    finger_width: float = 0.025    # finger link across z_g (pads are 22 mm)
    finger_length: float = 0.070   # fingertip -> end of the finger link
    palm_offset: float = 0.065     # fingertip -> palm plate face
    palm_length: float = 0.072     # palm plate face -> 0.137 behind the fingertip (housing)
    palm_width: float = 0.100      # along y (palm plate)
    palm_thickness: float = 0.075  # along z (housing diameter; conservative for the plate)
    include_camera: bool = True
    camera_back: float = 0.1025    # fingertip -> camera front face, along the approach
    camera_length: float = 0.025
    camera_width: float = 0.090    # along y
    camera_thickness: float = 0.025  # along z
    camera_z: float = -0.065       # camera centre on z_g
    clearance: float = 0.02        # pre-shape opening = width + clearance (control.executor)

    def opening(self, widths: ArrayLike) -> FloatArray:
        """Pre-shaped opening ``min(width + clearance, max_opening)`` (but never < width)."""
        w = np.asarray(widths, dtype=np.float64)
        return np.maximum(np.minimum(w + self.clearance, self.max_opening), w)


DEFAULT_GEOMETRY = GripperGeometry()


def gripper_boxes(widths: ArrayLike, depths: ArrayLike,
                  geometry: GripperGeometry = DEFAULT_GEOMETRY,
                  sweep: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """Gripper boxes in each grasp frame: centres ``(N, B, 3)`` and half extents ``(N, B, 3)``.

    Order: left finger (+y), right finger (−y), palm, [camera]. ``sweep`` extends every box
    toward −x (the last ``sweep`` metres of the approach).
    """
    g = geometry
    w = np.atleast_1d(np.asarray(widths, dtype=np.float64))
    d = np.broadcast_to(np.asarray(depths, dtype=np.float64), w.shape)
    o = g.opening(w)
    n = w.shape[0]
    # (u_lo, u_hi, y_lo, y_hi, z_lo, z_hi) per box, u relative to the fingertip plane.
    fy_lo, fy_hi = o / 2, o / 2 + g.finger_thickness
    hz = g.finger_width / 2
    zero, tip_back = np.zeros(n), np.full(n, -g.finger_length)
    spans = [
        (tip_back, zero, fy_lo, fy_hi, np.full(n, -hz), np.full(n, hz)),
        (tip_back, zero, -fy_hi, -fy_lo, np.full(n, -hz), np.full(n, hz)),
        (np.full(n, -g.palm_offset - g.palm_length), np.full(n, -g.palm_offset),
         np.full(n, -g.palm_width / 2), np.full(n, g.palm_width / 2),
         np.full(n, -g.palm_thickness / 2), np.full(n, g.palm_thickness / 2)),
    ]
    if g.include_camera:
        spans.append((np.full(n, -g.camera_back - g.camera_length), np.full(n, -g.camera_back),
                      np.full(n, -g.camera_width / 2), np.full(n, g.camera_width / 2),
                      np.full(n, g.camera_z - g.camera_thickness / 2),
                      np.full(n, g.camera_z + g.camera_thickness / 2)))
    lo = np.stack([np.stack([s[0] - sweep + d, s[2], s[4]], -1) for s in spans], 1)
    hi = np.stack([np.stack([s[1] + d, s[3], s[5]], -1) for s in spans], 1)
    return (lo + hi) / 2, (hi - lo) / 2


def box_corners_world(poses: FloatArray, centres: FloatArray, half: FloatArray) -> FloatArray:
    """``(N, B, 8, 3)`` world corners of grasp-frame boxes ``(N, B, 3)``, poses ``(N, 4, 4)``."""
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))  # (8, 3)
    local = centres[:, :, None, :] + signs[None, None] * half[:, :, None, :]
    n, nb = local.shape[:2]
    R_T = poses[:, :3, :3].transpose(0, 2, 1)
    return (local.reshape(n, nb * 8, 3) @ R_T).reshape(n, nb, 8, 3) + poses[:, None, None, :3, 3]


def _as_inputs(points: ArrayLike, poses: ArrayLike, widths: ArrayLike,
               depths: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    T = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    n = T.shape[0]
    w = np.broadcast_to(np.asarray(widths, dtype=np.float64), (n,)).copy()
    d = np.broadcast_to(np.asarray(depths, dtype=np.float64), (n,)).copy()
    return P, T, w, d


def collision_free(points_world: ArrayLike, grasp_poses_world: ArrayLike, widths: ArrayLike,
                   depths: ArrayLike, table_height: float | None, sweep: float = 0.10,
                   geometry: GripperGeometry = DEFAULT_GEOMETRY,
                   tree: cKDTree | None = None) -> NDArray[np.bool_]:
    """``(N,)`` True where the pre-shaped gripper, swept over the last ``sweep`` m, is free.

    A grasp collides when any scene point lies inside a finger, palm or camera box (each
    extended by ``sweep`` toward −x), or when any corner of those swept boxes lies below
    ``table_height + 0.003`` (skipped when ``table_height`` is None). The closing region is
    not part of any box, so the target object's own points may (must) be included.
    ``tree`` may pass a prebuilt ``cKDTree(points_world)`` to reuse across calls.
    """
    return collision_points(points_world, grasp_poses_world, widths, depths, table_height, sweep,
                            geometry, tree) == FREE


# collision_points' answer for a grasp whose gripper is free, and for one that hits the table.
FREE, TABLE = -1, -2


def collision_points(points_world: ArrayLike, grasp_poses_world: ArrayLike, widths: ArrayLike,
                     depths: ArrayLike, table_height: float | None, sweep: float = 0.10,
                     geometry: GripperGeometry = DEFAULT_GEOMETRY, tree: cKDTree | None = None,
                     hint: NDArray[np.intp] | None = None) -> NDArray[np.intp]:
    """:func:`collision_free` that says why: per grasp, the index of a cloud point inside the
    swept gripper, ``TABLE`` where a box corner is below the table, ``FREE`` (−1) where neither.

    ``hint`` ``(N,)`` names a cloud point per grasp to test first (−1: none), such as the point
    that hit the same pose 1 cm deeper (:func:`~simbench.geometry.box_query.first_hits`).
    """
    P, T, w, d = _as_inputs(points_world, grasp_poses_world, widths, depths)
    n = T.shape[0]
    out = np.full(n, FREE, dtype=np.intp)
    if n == 0:
        return out
    centres, half = gripper_boxes(w, d, geometry, sweep)
    if table_height is not None:
        corners = box_corners_world(T, centres, half)
        out[corners[..., 2].min(axis=(1, 2)) < table_height + 0.003] = TABLE
    idx = np.flatnonzero(out == FREE)
    if len(P) and idx.size:
        tr = tree if tree is not None else cKDTree(P)
        out[idx] = first_hits(tr, P, T[idx], centres[idx], half[idx],
                              hint=None if hint is None else np.asarray(hint)[idx])
    return out


def closing_region(widths: ArrayLike, depths: ArrayLike,
                   geometry: GripperGeometry = DEFAULT_GEOMETRY) -> tuple[FloatArray, FloatArray]:
    """Centre ``(N, 1, 3)`` and half extents ``(N, 1, 3)`` of the region between the pads.

    ``x ∈ [depth − pad_length, depth]``, ``|y| ≤ width/2``, ``|z| ≤ pad_width/2``.
    """
    w = np.atleast_1d(np.asarray(widths, dtype=np.float64))
    d = np.broadcast_to(np.asarray(depths, dtype=np.float64), w.shape)
    c = np.stack([d - geometry.pad_length / 2, np.zeros_like(w), np.zeros_like(w)], -1)
    h = np.stack([np.full_like(w, geometry.pad_length / 2), w / 2,
                  np.full_like(w, geometry.pad_width / 2)], -1)
    return c[:, None], h[:, None]


def closing_extent(points_world: ArrayLike, grasp_poses_world: ArrayLike, depths: ArrayLike,
                   geometry: GripperGeometry = DEFAULT_GEOMETRY,
                   tree: cKDTree | None = None) -> tuple[FloatArray, FloatArray]:
    """``(N,)`` lowest and highest closing-axis coordinate ``y`` of the points between the pads.

    The points the pads will meet are the ones in the closing region at full opening
    (:func:`closing_region` with ``max_opening``); NaN where there are none.
    """
    P, T, _, d = _as_inputs(points_world, grasp_poses_world, 0.0, depths)
    n = T.shape[0]
    if n == 0 or len(P) == 0:
        return np.full(n, np.nan), np.full(n, np.nan)
    g = geometry
    c, h = closing_region(np.full(n, g.max_opening), d, g)
    # The region is listed by pieces (as in the collision check), not one bounding ball: the
    # 85 mm × pad box fills a seventh of its ball, and the listing dominated detect() times.
    grasp, rel = box_points(P, T, c[:, 0], h[:, 0], tree if tree is not None else cKDTree(P))
    lo = reduce_rows(np.minimum, grasp, rel[:, 1], n, np.nan)
    hi = reduce_rows(np.maximum, grasp, rel[:, 1], n, np.nan)
    return lo, hi


def enclosing_widths(points_world: ArrayLike, grasp_poses_world: ArrayLike, depths: ArrayLike,
                     margin: float = 0.005, geometry: GripperGeometry = DEFAULT_GEOMETRY,
                     tree: cKDTree | None = None) -> FloatArray:
    """``(N,)`` the width that encloses the points between the pads, NaN where there are none.

    The pads close symmetrically about the grasp centre, so the width that just encloses the
    points they will meet (:func:`closing_extent`) is ``2·max|y|``; ``margin`` is added
    (noisy depth, the object's unseen far side) and the result clipped to ``max_opening``.
    """
    lo, hi = closing_extent(points_world, grasp_poses_world, depths, geometry, tree)
    return np.minimum(2.0 * np.maximum(-lo, hi) + margin, geometry.max_opening)


def points_between_fingers(points_world: ArrayLike, grasp_poses_world: ArrayLike,
                           widths: ArrayLike, depths: ArrayLike,
                           geometry: GripperGeometry = DEFAULT_GEOMETRY,
                           tree: cKDTree | None = None) -> NDArray[np.int64]:
    """``(N,)`` number of scene points in each grasp's closing region (0 = empty grasp).

    The region is the box the pads sweep when closing to ``width`` (:func:`closing_region`).
    """
    P, T, w, d = _as_inputs(points_world, grasp_poses_world, widths, depths)
    if T.shape[0] == 0 or len(P) == 0:
        return np.zeros(T.shape[0], dtype=np.int64)
    c, h = closing_region(w, d, geometry)
    tr = tree if tree is not None else cKDTree(P)
    return points_in_boxes(tr, P, T, c, h, count=True)


def lowest_fingertip_z(R: ArrayLike, tcp: ArrayLike, widths: ArrayLike,
                       geometry: GripperGeometry = DEFAULT_GEOMETRY) -> FloatArray:
    """``(N,)`` world z of the lowest inner fingertip corner at the pre-shaped opening.

    Grasp axes ``R`` (N, 3, 3) world, pad centres ``tcp`` (N, 3): the fingertip edge centre
    is ``tcp + (pad_length/2)·x`` and its inner corners lie ``±(o/2)·y ± (pad_width/2)·z``
    from it, so the lowest is ``tip_z − |y_z| o/2 − |z_z| pad_width/2``.
    """
    Rm = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    p = np.asarray(tcp, dtype=np.float64).reshape(-1, 3)
    g = geometry
    tip = p[:, 2] + Rm[:, 2, 0] * g.pad_length / 2
    return tip - np.abs(Rm[:, 2, 1]) * g.opening(widths) / 2 - np.abs(Rm[:, 2, 2]) * g.pad_width / 2
