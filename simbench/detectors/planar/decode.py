"""Network maps → image-space peaks → 6-DoF top-down grasps in the camera frame.

**Peaks** (GG-CNN inference, AAU handover thesis §4.1.4): Q is smoothed with a Gaussian (σ = 2 px;
GG-CNN's post-processing uses σ = 2 for Q and angle and σ = 1 for width, as here); local
maxima of the smoothed Q within a ``(2r+1)²`` window (non-maximum suppression, r = ``min_distance``)
above ``threshold`` are the grasps, best first, at most ``max_grasps``.

**Grasp in the image**: at a peak pixel ``(u, v)``, ``θ = ½ atan2(sin 2θ, cos 2θ)`` and
``w_px = 150 · width`` (crop pixels; 150 is the GG-CNN width normalisation).

**6-DoF** (camera frame, OpenCV): the approach is the camera's optical axis ``x_g = e_z``
(the grasps are "perpendicular to the image", GG-CNN's assumption; the benchmark's wrist
camera looks down at the table); the closing axis lies in the image plane at θ,
``y_g = (cos θ, sin θ, 0)`` (u right, v down = camera x, y), ``z_g = x_g × y_g``; the grasp
point is the back-projected pixel ``t = z K⁻¹ [u, v, 1]ᵀ`` at its (inpainted) depth ``z``,
the fingertips ``depth`` = 0.02 m beyond it (graspnetAPI's default depth column); the width
in metres is ``w = w_px · z / fx`` (image px), clipped to the 2F-85 stroke [0, 0.085] m.
"""
from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter

from simbench.api.grasps import GraspSet
from simbench.detectors.planar.crops import Crop
from simbench.detectors.planar.rectangles import WIDTH_SCALE_PX, PlanarGrasps

__all__ = ["MAX_WIDTH", "GRASP_DEPTH", "smooth_maps", "find_peaks", "planar_to_grasps",
           "decode_maps"]

FloatArray = NDArray[np.float64]
MAX_WIDTH = 0.085     # 2F-85 stroke (docs/robot.md)
GRASP_DEPTH = 0.02    # graspnetAPI default depth column (fingertips 2 cm beyond t)


def _blur(img: NDArray[np.floating], sigma: float) -> NDArray[np.float32]:
    return cv2.GaussianBlur(np.asarray(img, np.float32), (0, 0), sigmaX=sigma,
                            borderType=cv2.BORDER_REPLICATE)


def smooth_maps(maps: NDArray[np.floating]) -> tuple[NDArray[np.float32], FloatArray,
                                                      NDArray[np.float32]]:
    """``(Q, θ, width)`` from raw ``(4, S, S)`` outputs: Q and the angle maps blurred with
    σ = 2, width with σ = 1 (GG-CNN post-processing); θ = ½ atan2(sin, cos)."""
    q = _blur(maps[0], 2.0)
    theta = 0.5 * np.arctan2(_blur(maps[2], 2.0), _blur(maps[1], 2.0)).astype(np.float64)
    return q, theta, _blur(maps[3], 1.0)


def find_peaks(q: NDArray[np.floating], threshold: float = 0.1, min_distance: int = 5,
               max_grasps: int = 50, border: int = 2) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Rows, cols of local maxima of ``q`` (window ``2·min_distance+1``) above ``threshold``,
    best first, at most ``max_grasps``; pixels within ``border`` of the edge are skipped."""
    q = np.asarray(q, np.float32)
    peak = (q == maximum_filter(q, size=2 * min_distance + 1, mode="nearest")) & (q > threshold)
    if border > 0:
        peak[:border], peak[-border:], peak[:, :border], peak[:, -border:] = False, False, False, False
    r, c = np.nonzero(peak)
    order = np.argsort(-q[r, c], kind="stable")[:max_grasps]
    return r[order], c[order]


def planar_to_grasps(planar: PlanarGrasps, K: FloatArray, depth: FloatArray | None = None,
                     max_width: float = MAX_WIDTH, grasp_depth: float = GRASP_DEPTH) -> GraspSet:
    """Image-space grasps (image pixels, ``planar.z`` metres) → top-down camera-frame grasps.

    ``depth`` overrides ``planar.z``. Grasps without positive depth are dropped.
    """
    K = np.asarray(K, dtype=np.float64)
    z = np.asarray(planar.z if depth is None else depth, dtype=np.float64)
    ok = z > 0
    u, v, th, z = planar.u[ok], planar.v[ok], planar.theta[ok], z[ok]
    n = len(z)
    if n == 0:
        return GraspSet.empty()
    t = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    R = np.zeros((n, 3, 3))
    R[:, 2, 0] = 1.0                                   # x_g: approach = optical axis
    R[:, 0, 1], R[:, 1, 1] = np.cos(th), np.sin(th)    # y_g: closing axis in the image
    R[:, 0, 2], R[:, 1, 2] = -np.sin(th), np.cos(th)   # z_g = x_g × y_g
    width = np.clip(planar.width_px[ok] * z / K[0, 0], 0.0, max_width)
    return GraspSet.from_components(planar.score[ok], width, R, t, depths=grasp_depth)


def decode_maps(maps: NDArray[np.floating], crop: Crop, depth_crop: NDArray[np.floating],
                K: FloatArray, threshold: float = 0.1, min_distance: int = 5,
                max_grasps: int = 50) -> GraspSet:
    """Raw ``(4, S, S)`` network output on ``crop`` → camera-frame GraspSet (best first).

    ``depth_crop`` is the crop's inpainted metric depth (:func:`~simbench.detectors.planar.crops.depth_input`).
    """
    q, theta, width = smooth_maps(maps)
    r, c = find_peaks(q, threshold, min_distance, max_grasps)
    u, v = crop.to_image(c.astype(np.float64), r.astype(np.float64))
    planar = PlanarGrasps(np.asarray(u, np.float64), np.asarray(v, np.float64), theta[r, c],
                          np.clip(width[r, c], 0, None) * WIDTH_SCALE_PX / crop.scale,
                          q[r, c].astype(np.float64),
                          np.asarray(depth_crop, np.float64)[r, c])
    return planar_to_grasps(planar, K)
