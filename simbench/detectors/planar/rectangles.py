"""6-DoF grasp labels → planar grasps → GG-CNN target maps (Q, cos 2θ, sin 2θ, width).

**Which labels become planar grasps.** A planar grasp is executed along the camera's optical
axis (:mod:`simbench.detectors.planar.decode`), so a camera-frame label is kept when its approach
``a = R[:, 0]`` is within ``max_tilt`` of the optical axis ``e_z``: ``a·e_z ≥ cos max_tilt``.
The default 30° is about half the spacing of the dataset's 24 Fibonacci approach directions
(≈ 41° apart: ``sqrt(4π/24)`` rad), so each surface point keeps ~1–2 of its approaches.
Labels whose point is hidden (its ``z`` more than ``occlusion_tol`` behind the clean depth at
its pixel) are dropped: the network cannot see them.

**Projection** (OpenCV camera, ``K``): the centre ``(u, v) = (fx x/z + cx, fy y/z + cy)`` of
the label point ``t``; the image angle of the closing axis ``c = R[:, 1]`` is
``θ = atan2(Δv, Δu)`` of the projected finger points ``t ± (w/2) c``, wrapped to
``[−π/2, π/2)`` (a parallel gripper is symmetric under θ → θ + π); the width in pixels is
``w_px = w · fx / z`` (the pinhole scale at the grasp's depth).

**Maps** (GG-CNN, Morrison et al. RSS 2018, §IV-B, as the AAU handover thesis §4.1.2
describes): each grasp is drawn as the *centre third* of its rectangle — ``w_px/3`` along θ
by the jaw size across (here the 2F-85 pad, 22 mm, docs/robot.md, in pixels) — into Q (= 1
inside, 0 elsewhere, as the paper), the angle maps ``cos 2θ, sin 2θ`` and the width map
``w_px / 150`` (GG-CNN caps widths at 150 px, AAU handover thesis §4.1.1). Grasps are drawn
in ascending score (``1.1 − μ``) so where rectangles overlap the best-scoring grasp's angle
and width win (GG-CNN draws in file order).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GraspSet
from simbench.detectors.planar.crops import Crop

__all__ = [
    "JAW_M",
    "MAX_TILT_DEG",
    "WIDTH_SCALE_PX",
    "PlanarGrasps",
    "GraspMaps",
    "planar_from_grasps",
    "render_maps",
    "view_tilt_deg",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]

MAX_TILT_DEG = 30.0      # approach within 30° of the optical axis (see module doc)
JAW_M = 0.022            # 2F-85 pad width (docs/robot.md): the rectangle's short side
WIDTH_SCALE_PX = 150.0   # GG-CNN width normalisation: width_px / 150 (AAU handover thesis §4.1.1)


def wrap_angle(theta: NDArray[np.floating]) -> FloatArray:
    """Angles wrapped to ``[−π/2, π/2)`` (a parallel-jaw grasp is symmetric under +π)."""
    return (np.asarray(theta, dtype=np.float64) + np.pi / 2) % np.pi - np.pi / 2


def view_tilt_deg(world_T_cam: FloatArray) -> float:
    """Angle between the camera's optical axis and straight down (world −z), degrees."""
    z = np.asarray(world_T_cam, dtype=np.float64)[:3, 2]
    return float(np.degrees(np.arccos(np.clip(-z[2], -1.0, 1.0))))


@dataclass(frozen=True)
class PlanarGrasps:
    """N image-space grasps: centre ``(u, v)`` px, angle θ rad, width px, score, depth z (m)."""

    u: FloatArray
    v: FloatArray
    theta: FloatArray
    width_px: FloatArray
    score: FloatArray
    z: FloatArray

    def __len__(self) -> int:
        return int(self.u.shape[0])

    def select(self, mask: NDArray[np.bool_]) -> PlanarGrasps:
        """The grasps where ``mask`` is True."""
        return PlanarGrasps(self.u[mask], self.v[mask], self.theta[mask], self.width_px[mask],
                            self.score[mask], self.z[mask])

    def in_crop(self, crop: Crop) -> PlanarGrasps:
        """The grasps in ``crop``'s pixels: centres by :meth:`Crop.to_crop`, widths × scale."""
        u, v = crop.to_crop(self.u, self.v)
        return PlanarGrasps(np.asarray(u, np.float64), np.asarray(v, np.float64),
                            self.theta.copy(), self.width_px * crop.scale, self.score.copy(),
                            self.z.copy())


def planar_from_grasps(grasps: GraspSet, K: FloatArray,
                       clean_depth: NDArray[np.floating] | None = None,
                       max_tilt_deg: float = MAX_TILT_DEG,
                       occlusion_tol: float = 0.01) -> PlanarGrasps:
    """Camera-frame 6-DoF grasps → the planar grasps of those near the optical axis.

    ``clean_depth`` (H, W metres), when given, drops labels hidden behind a nearer surface
    and those projecting outside the image.
    """
    K = np.asarray(K, dtype=np.float64)
    R, t, w = grasps.rotations, grasps.translations, grasps.widths
    keep = (R[:, 2, 0] >= np.cos(np.radians(max_tilt_deg))) & (t[:, 2] > 1e-6)
    R, t, w, s = R[keep], t[keep], w[keep], grasps.scores[keep]
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]

    def project(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        return fx * p[:, 0] / p[:, 2] + cx, fy * p[:, 1] / p[:, 2] + cy

    u, v = project(t)
    c = R[:, :, 1]
    ua, va = project(t + 0.5 * w[:, None] * c)
    ub, vb = project(t - 0.5 * w[:, None] * c)
    theta = wrap_angle(np.arctan2(va - vb, ua - ub))
    out = PlanarGrasps(u, v, theta, w * fx / t[:, 2], s, t[:, 2].copy())
    if clean_depth is None:
        return out
    d = np.asarray(clean_depth, dtype=np.float64)
    h, wd = d.shape
    iu, iv = np.rint(u).astype(np.int64), np.rint(v).astype(np.int64)
    inside = (iu >= 0) & (iu < wd) & (iv >= 0) & (iv < h)
    seen = np.zeros(len(out), dtype=bool)
    dz = d[iv[inside], iu[inside]]
    seen[inside] = (dz > 0) & (out.z[inside] <= dz + occlusion_tol)
    return out.select(seen)


@dataclass(frozen=True)
class GraspMaps:
    """GG-CNN targets, each (S, S) float32: quality, cos 2θ, sin 2θ, width_px / 150."""

    q: NDArray[np.float32]
    cos2: NDArray[np.float32]
    sin2: NDArray[np.float32]
    width: NDArray[np.float32]

    def stack(self) -> NDArray[np.float32]:
        """(4, S, S) in the network's output order."""
        return np.stack([self.q, self.cos2, self.sin2, self.width])


def _rect(u: float, v: float, theta: float, length: float, breadth: float) -> NDArray[np.int32]:
    """Corners (4, 2) of a rectangle centred at (u, v), ``length`` along θ, ``breadth`` across,
    in cv2's fixed-point format (4 fractional bits) for sub-pixel accuracy."""
    d = np.array([np.cos(theta), np.sin(theta)]) * length / 2
    n = np.array([-np.sin(theta), np.cos(theta)]) * breadth / 2
    c = np.array([u, v])
    pts = np.stack([c + d + n, c + d - n, c - d - n, c - d + n])
    return np.rint(pts * 16).astype(np.int32)


def render_maps(planar: PlanarGrasps, size: int, jaw_px: FloatArray | float,
                width_scale: float = WIDTH_SCALE_PX) -> GraspMaps:
    """Draw the centre-third rectangles of ``planar`` (already in crop pixels) into maps.

    ``jaw_px``: the rectangle's short side in pixels (scalar or per grasp). Each rectangle
    is at least one pixel in both directions so that every grasp marks its centre pixel.
    """
    q = np.zeros((size, size), np.float32)
    maps = [np.zeros((size, size), np.float32) for _ in range(3)]
    jaw = np.broadcast_to(np.asarray(jaw_px, dtype=np.float64), (len(planar),))
    width_val = np.clip(planar.width_px, 0, width_scale) / width_scale
    for i in np.argsort(planar.score, kind="stable"):
        poly = _rect(planar.u[i], planar.v[i], planar.theta[i],
                     max(planar.width_px[i] / 3, 1.0), max(jaw[i], 1.0))
        vals = (np.cos(2 * planar.theta[i]), np.sin(2 * planar.theta[i]), width_val[i])
        cv2.fillConvexPoly(q, poly, 1.0, lineType=cv2.LINE_8, shift=4)
        for m, val in zip(maps, vals):
            cv2.fillConvexPoly(m, poly, float(val), lineType=cv2.LINE_8, shift=4)
    return GraspMaps(q, *maps)
