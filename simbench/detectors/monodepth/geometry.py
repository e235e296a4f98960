"""Camera-geometry inputs of the depth network: the table-plane depth prior, resolutions.

A monocular network cannot know metric scale from pixels alone; a robot does know its
camera pose (``world_T_cam``, from the arm's kinematics) and its table (a workcell
constant; table4: the plane z = 0, ``simbench/scenes/table4.toml``). The depth at which pixel
(u, v) would meet the table plane ``z_w = h`` is exact:

    ray  r = R_wc K⁻¹ [u, v, 1]ᵀ  (world direction of unit camera z-depth)
    d_plane(u, v) = (h − t_z) / r_z      when r_z < 0 (the ray goes down), else no hit

The network predicts ``log d = log d_plane + residual``: table pixels need residual 0,
objects a negative one (they stand on the table, nearer to the camera).
"""
from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["PRIOR_MAX_M", "PRIOR_MIN_M", "block_mean_depth", "camera_height", "plane_prior", "scale_intrinsics",
           "shrink_rgb"]

FloatArray = NDArray[np.float64]

# Clip range of the prior, metres: the dataset's cameras are 0.35-0.60 m from the workspace
# centre (simbench/dataset/views.py); rays beyond ~2 m graze the horizon, where the
# table is no longer what the camera sees (floor, nothing).
PRIOR_MIN_M = 0.1
PRIOR_MAX_M = 2.0


def scale_intrinsics(K: FloatArray, factor: int) -> FloatArray:
    """K of an image shrunk by integer ``factor`` with ``factor × factor`` block averaging.

    Block (i, j) covers source pixels ``f·i … f·i + f − 1``, whose centre is
    ``f·i + (f − 1)/2``; so ``c' = (c − (f − 1)/2) / f`` and ``f' = f_x / f``.
    """
    K = np.asarray(K, dtype=np.float64)
    out = K.copy()
    out[0, 0], out[1, 1] = K[0, 0] / factor, K[1, 1] / factor
    out[0, 2] = (K[0, 2] - (factor - 1) / 2) / factor
    out[1, 2] = (K[1, 2] - (factor - 1) / 2) / factor
    return out


def camera_height(world_T_cam: FloatArray, table_z: float = 0.0) -> float:
    """Height of the camera centre above the table plane, metres (≥ 1 cm)."""
    return max(float(np.asarray(world_T_cam)[2, 3]) - table_z, 0.01)


def plane_prior(K: FloatArray, world_T_cam: FloatArray, height: int, width: int,
                table_z: float = 0.0) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(d_plane, hit)``: (H, W) depth of the table plane per pixel (clipped) and a 0/1 mask.

    ``hit`` is 1 where the ray meets the plane within ``PRIOR_MAX_M``; elsewhere
    ``d_plane = PRIOR_MAX_M``.
    """
    K = np.asarray(K, dtype=np.float64)
    T = np.asarray(world_T_cam, dtype=np.float64)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    # World z-component of R_wc [(u − cx)/fx, (v − cy)/fy, 1]ᵀ.
    rz = (T[2, 0] * (u - K[0, 2]) / K[0, 0] + T[2, 1] * (v - K[1, 2]) / K[1, 1] + T[2, 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(rz < -1e-9, (table_z - T[2, 3]) / rz, np.inf)
    hit = (d > 0) & (d <= PRIOR_MAX_M)
    d = np.clip(np.where(hit, d, PRIOR_MAX_M), PRIOR_MIN_M, PRIOR_MAX_M)
    return d.astype(np.float32), hit.astype(np.float32)


def block_mean_depth(depth: NDArray[np.floating], factor: int,
                     max_spread_m: float = 0.01) -> NDArray[np.float32]:
    """Depth shrunk by ``factor``: the mean of each block, 0 where a block is mixed.

    A block is dropped (0 = no target) when any of its pixels is invalid (0) or its depths
    spread over more than ``max_spread_m`` (an edge between two surfaces, whose mean would
    be a depth that no surface has). Trailing rows/columns that do not fill a block are cut.
    """
    d = np.asarray(depth, dtype=np.float32)
    h, w = d.shape[0] // factor, d.shape[1] // factor
    b = d[: h * factor, : w * factor].reshape(h, factor, w, factor).transpose(0, 2, 1, 3)
    b = b.reshape(h, w, factor * factor)
    lo, hi = b.min(-1), b.max(-1)
    ok = (lo > 0) & (hi - lo <= max_spread_m)
    return np.where(ok, b.mean(-1), 0.0).astype(np.float32)


def shrink_rgb(rgb: NDArray[np.uint8], factor: int) -> NDArray[np.uint8]:
    """RGB block-averaged by ``factor`` (trailing rows/columns that do not fill a block cut)."""
    h, w = rgb.shape[0] // factor, rgb.shape[1] // factor
    src = np.ascontiguousarray(rgb[: h * factor, : w * factor])
    return src if factor == 1 else cv2.resize(src, (w, h), interpolation=cv2.INTER_AREA)
