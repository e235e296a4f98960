"""From one object's top-plane grasp to scored, collision-checked GraspNet rows.

The paper (Yin et al.) executes one grasp per object, its three-finger gripper closing on the
long sides of the top rectangle. For the 2F-85 here each plane gives up to four candidates:

- closing across the long sides (the paper's grasp, ``y = V_ac``) and, when the long side
  fits the gripper, across the short sides (``y = V_ab``, score × 0.8); on a round top
  (long/short < 1.3) also turned by −45°, 45°, 90° (score × 0.9);
- each also turned by π about the approach (fingers swapped, the wrist camera moved to
  the other side of the hand);
- pad centres 20 and 30 mm below the plane centre along the approach (antipodal's depths),
  raised so the lowest corner of the fingers stays ≥ 6 mm above the table (on a tilted
  approach that corner is the outer edge of the lower finger, not the fingertip centre), as
  long as ≥ 12 mm of the 35 mm pads still reach below the top (so objects ≥ 18 mm tall get
  grasps).

Width: the paper's ``W`` is the rectangle's short side, which is the object's width only
for its box-topped parts; for curved objects (a lying cylinder's top plane is a thin strip)
the opening must span the object itself, so ``width = max(W, extent) + 10 mm`` where
``extent`` is the object's spread along the closing axis within ±15 mm of the centre, the
grasp is re-centred on that spread, and objects wider than 80 mm are skipped (2F-85 stroke
85 mm, docs/robot.md; widths are clipped to 0.085). Score (ours; the paper has none):
``support · cos(tilt) · fit · factors`` with support = plane inliers / cluster points, tilt = angle
between approach and the table's downward normal, fit = ``1 − 0.15·clip((w − 0.06)/0.02)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simbench.detectors.hudr.grasp_from_plane import PlaneGrasp
from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry

__all__ = ["Candidates", "plane_candidates"]

FloatArray = NDArray[np.float64]
PAD_DEPTHS = (0.02, 0.03)      # pad centre below the top surface (as simbench antipodal)
TIP_CLEARANCE = 0.006          # fingertips above the table (antipodal: 8 mm; the gripper
                               # model's table test allows 3 mm)
MIN_PAD_OVERLAP = 0.012        # pad length (of 35 mm) that must reach below the top (ours)
WIDTH_MARGIN = 0.010
MAX_OBJECT_WIDTH = 0.080
ROUND_ASPECT = 1.3             # long/short side below which the top counts as round (ours)
ROUND_TURNS_DEG = (-45.0, 45.0, 90.0)
# (width margin, shift along the closing axis, score factor): wider and off-centre openings
# (ours) for when a finger meets a neighbour or a part of the object outside its cluster;
# a shift stays below half the margin, so both pads still start outside the object.
_VARIANTS = ((WIDTH_MARGIN, 0.0, 1.0), (0.025, 0.0, 0.95), (0.025, -0.008, 0.9),
             (0.025, 0.008, 0.9), (0.040, 0.0, 0.9), (0.040, -0.008, 0.85), (0.040, 0.008, 0.85))

@dataclass(frozen=True)
class Candidates:
    """Camera-frame candidates: rotations (N, 3, 3), centres (N, 3), widths, depths, scores."""

    R: FloatArray
    t: FloatArray
    width: FloatArray
    depth: FloatArray
    score: FloatArray

    @staticmethod
    def concat(parts: list[Candidates]) -> Candidates:
        """All candidates of ``parts`` in one set (empty parts allowed)."""
        if not parts:
            return Candidates(np.zeros((0, 3, 3)), np.zeros((0, 3)), *(np.zeros(0),) * 3)
        return Candidates(*(np.concatenate([getattr(p, f) for p in parts])
                            for f in ("R", "t", "width", "depth", "score")))


def _pad_depths(h_c: float, cos_tilt: float, y_up: float, z_up: float, width: float,
                geometry: GripperGeometry) -> FloatArray:
    """Pad-centre depths below the top (of ``PAD_DEPTHS``) that keep the fingers off the table.

    The lowest corner of a finger box (``simbench.geometry.gripper``: |y| up to o/2 + finger
    thickness, |z| ≤ finger width / 2 at the fingertip plane) lies
    ``(o/2 + finger_thickness)·|y·up| + (finger_width/2)·|z·up|`` below the fingertip centre,
    so a grasp tilted a few degrees from the table normal needs a shallower depth than an
    upright one for the same ``TIP_CLEARANCE`` (the collision check tests those corners).
    """
    g = geometry
    drop = (g.opening(width) / 2 + g.finger_thickness) * y_up + g.finger_width / 2 * z_up
    d_lim = (h_c - TIP_CLEARANCE - drop) / cos_tilt - g.pad_length / 2
    depths = np.array(sorted({min(d, d_lim) for d in PAD_DEPTHS}))
    # The pads reach pad_length/2 + depth below the top surface along the approach.
    return depths[depths + g.pad_length / 2 >= MIN_PAD_OVERLAP]


def plane_candidates(pg: PlaneGrasp, cluster: FloatArray, support: float, up: FloatArray,
                     table_offset: float,
                     geometry: GripperGeometry = DEFAULT_GEOMETRY) -> Candidates:
    """Candidates for one plane grasp ``pg`` of an object whose points are ``cluster``.

    ``up`` is the table normal toward the camera and ``table_offset`` its ``d``
    (height above the table ``h(p) = up·p + d``), camera frame.
    """
    x = pg.R[:, 0]
    out: list[Candidates] = []
    y0 = pg.R[:, 1]
    dirs = [(y0, 1.0, pg.width)]
    if pg.long_side <= MAX_OBJECT_WIDTH:
        dirs.append((np.cross(y0, x), 0.8, pg.long_side))
    if pg.long_side <= ROUND_ASPECT * pg.width:     # round top: any closing angle fits
        for a in np.deg2rad(ROUND_TURNS_DEG):
            dirs.append((np.cos(a) * y0 + np.sin(a) * np.cross(x, y0), 0.9, pg.width))
    for y, factor, plane_w in dirs:
        along = np.cross(x, y)
        rel = cluster - pg.centre
        near = np.abs(rel @ along) <= 0.015
        s = rel[near] @ y if near.any() else np.zeros(1)
        lo, hi = float(s.min()), float(s.max())
        extent = hi - lo
        span = max(plane_w, extent)
        if span > MAX_OBJECT_WIDTH:
            continue
        centre = pg.centre + 0.5 * (lo + hi) * y if extent > plane_w else pg.centre
        cos_tilt = float(-(x @ up))
        if cos_tilt <= 0.1:
            continue
        h_c = float(up @ centre + table_offset)
        R = np.stack([x, y, np.cross(x, y)], axis=1)
        # The same two-finger grasp turned by π about the approach puts the wrist camera
        # (off-axis on the hand, simbench.geometry.gripper) on the other side.
        R2 = np.stack([R, R @ np.diag([1.0, -1.0, -1.0])])
        for margin_w, shift, penalty in _VARIANTS:
            width = min(span + margin_w, geometry.max_opening)
            if margin_w > WIDTH_MARGIN and width < span + margin_w:
                continue                       # clipped: the same opening as a smaller margin
            depths = _pad_depths(h_c, cos_tilt, abs(float(y @ up)), abs(float(R[:, 2] @ up)), width, geometry)
            if depths.size == 0:
                continue
            fit = 1 - 0.15 * np.clip((width - 0.06) / 0.02, 0, 1)
            score = support * cos_tilt * fit * factor * penalty
            n = 2 * depths.size
            out.append(Candidates(R=np.repeat(R2, depths.size, 0),
                                  t=np.repeat((centre + shift * y)[None], n, 0),
                                  width=np.full(n, width),
                                  depth=np.tile(depths, 2) + geometry.pad_length / 2,
                                  score=np.full(n, score)))
    return Candidates.concat(out)
