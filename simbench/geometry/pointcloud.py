"""Depth images to camera-frame points and surface normals (OpenCV camera frame).

Pinhole back-projection: a pixel ``(u, v)`` (column, row; pixel centres at integer
coordinates) with z-depth ``z`` is the camera-frame point

    X = z · K⁻¹ [u, v, 1]ᵀ = ((u − cx) z / fx, (v − cy) z / fy, z).

Depth is float32 metres with 0 = invalid (docs/conventions.md); invalid pixels give the zero point
and the zero normal.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["depth_to_points", "depth_to_valid_points", "estimate_table_height", "normals_at_pixels",
           "normals_from_depth", "pixel_rays", "pixels_to_points", "transform_points", "voxel_downsample"]

FloatArray = NDArray[np.float64]


def _check_depth(depth: NDArray[np.floating]) -> NDArray[np.float64]:
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {d.shape}")
    return d


def pixel_rays(K: NDArray[np.floating], height: int, width: int) -> NDArray[np.float64]:
    """(H, W, 3) rays ``K⁻¹ [u, v, 1]ᵀ`` (z component 1, not unit length)."""
    K = np.asarray(K, dtype=np.float64)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    u = (np.arange(width, dtype=np.float64) - cx) / fx
    v = (np.arange(height, dtype=np.float64) - cy) / fy
    rays = np.empty((height, width, 3))
    rays[..., 0] = u[None, :]
    rays[..., 1] = v[:, None]
    rays[..., 2] = 1.0
    return rays


def depth_to_points(depth: NDArray[np.floating], K: NDArray[np.floating]) -> NDArray[np.float64]:
    """(H, W, 3) camera-frame points ``z · K⁻¹ [u, v, 1]ᵀ``; invalid pixels (z ≤ 0) give 0."""
    d = _check_depth(depth)
    d = np.where(np.isfinite(d) & (d > 0), d, 0.0)
    return pixel_rays(K, *d.shape) * d[..., None]


def depth_to_valid_points(depth: NDArray[np.floating], K: NDArray[np.floating]) -> NDArray[np.float64]:
    """(N, 3) points of the valid pixels in row-major order.

    The order matches boolean indexing with ``depth > 0``, so per-point colours are
    ``rgb[depth > 0]``.
    """
    d = _check_depth(depth)
    return depth_to_points(d, K)[np.isfinite(d) & (d > 0)]


def normals_from_depth(depth: NDArray[np.floating], K: NDArray[np.floating],
                       window: int = 2, max_jump_m: float = 0.02) -> NDArray[np.float64]:
    """(H, W, 3) unit surface normals in the camera frame, pointing toward the camera.

    With central differences over ``window`` pixels,
    ``t_u = X(u+w, v) − X(u−w, v)`` and ``t_v = X(u, v+w) − X(u, v−w)``, the normal is
    ``n = (t_u × t_v) / |t_u × t_v|``, flipped so that ``n · X < 0`` (it faces the camera at
    the origin). A pixel gets the zero normal when it or any of its four stencil neighbours
    is invalid, lies outside the image, or differs from it in depth by more than
    ``max_jump_m`` (a depth discontinuity, not a surface).
    """
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    d = _check_depth(depth)
    h, w = d.shape
    valid = np.isfinite(d) & (d > 0)
    pts = depth_to_points(d, K)

    # Neighbours X(u±w), X(v±w), padded with invalid (zero depth) outside the image.
    pad = window
    P = np.pad(pts, ((pad, pad), (pad, pad), (0, 0)))
    Z = np.pad(np.where(valid, d, 0.0), pad)
    sl = slice(pad, pad + h), slice(pad, pad + w)

    def shifted(arr: NDArray[np.float64], dv: int, du: int) -> NDArray[np.float64]:
        return arr[pad + dv: pad + dv + h, pad + du: pad + du + w]

    right, left = shifted(P, 0, window), shifted(P, 0, -window)
    down, up = shifted(P, window, 0), shifted(P, -window, 0)
    ok = valid.copy()
    zc = Z[sl]
    for dv, du in ((0, window), (0, -window), (window, 0), (-window, 0)):
        zn = shifted(Z, dv, du)
        ok &= (zn > 0) & (np.abs(zn - zc) <= max_jump_m)

    n = np.cross(right - left, down - up)
    norm = np.linalg.norm(n, axis=-1)
    ok &= norm > 1e-12
    n = np.where(ok[..., None], n / np.where(norm > 0, norm, 1.0)[..., None], 0.0)
    # Orient toward the camera: the vector from the point to the origin is −X.
    flip = np.einsum("hwc,hwc->hw", n, pts) > 0
    n[flip] *= -1.0
    return n


def normals_at_pixels(depth: NDArray[np.float64], K: NDArray[np.float64], rows: NDArray[np.intp], cols: NDArray[np.intp],
                  window: int = 2, max_jump_m: float = 0.02) -> NDArray[np.float64]:
    """Camera-frame unit normals at pixels ``(rows, cols)``, toward the camera; 0 if undefined.

    The stencil of :func:`normals_from_depth` evaluated at the given pixels only (the whole
    640×480 frame costs ~0.25–0.4 s here; detectors and the GA-Grasp input need a sample):
    ``n ∝ (X(u+w) − X(u−w)) × (X(v+w) − X(v−w))``, undefined when a neighbour is outside
    the image, invalid, or more than ``max_jump_m`` away in depth.
    """
    h, w = depth.shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    z0 = depth[rows, cols]

    def point(r: NDArray[np.intp], c: NDArray[np.intp]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        z = np.where(inside, depth[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)], 0.0)
        ok = inside & (z > 0) & (np.abs(z - z0) <= max_jump_m)
        return np.stack([(c - cx) * z / fx, (r - cy) * z / fy, z], -1), ok

    (pr, a), (pl, b) = point(rows, cols + window), point(rows, cols - window)
    (pd, c), (pu, d) = point(rows + window, cols), point(rows - window, cols)
    n = np.cross(pr - pl, pd - pu)
    norm = np.linalg.norm(n, axis=1)
    ok = a & b & c & d & (norm > 1e-12)
    n = np.where(ok[:, None], n / np.where(norm > 0, norm, 1.0)[:, None], 0.0)
    X = np.stack([(cols - cx) * z0 / fx, (rows - cy) * z0 / fy, z0], -1)
    return np.where((np.einsum("ni,ni->n", n, X) > 0)[:, None], -n, n)


def transform_points(T: NDArray[np.floating], pts: NDArray[np.floating]) -> NDArray[np.float64]:
    """Apply the rigid 4×4 transform ``T`` to points of shape (..., 3): ``R p + t``."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"T must be (4, 4), got {T.shape}")
    p = np.asarray(pts, dtype=np.float64)
    if p.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p @ T[:3, :3].T + T[:3, 3]


def voxel_downsample(points: FloatArray, voxel: float) -> NDArray[np.intp]:
    """Indices (sorted) of one point per occupied ``voxel`` cube: the first in input order."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(P) == 0:
        return np.zeros(0, dtype=np.intp)
    cell = np.floor(P / voxel).astype(np.int64)
    cell -= cell.min(0)
    _, first = np.unique(np.ravel_multi_index(cell.T, cell.max(0) + 1), return_index=True)
    return np.sort(first)


def estimate_table_height(z: FloatArray, bin_size: float = 0.002, min_frac: float = 0.02) -> float:
    """World z of the table: the lowest large horizontal plane in the cloud.

    Histogram ``z`` over the lowest 0.5 m in ``bin_size`` bins; take the lowest bin holding
    at least ``min_frac`` of the points and a quarter of the fullest bin, then the median of
    ``z`` within ±5 mm of it (robust to the d435 noise, ~1 mm RMS at 0.5 m).
    """
    z = np.asarray(z, dtype=np.float64)
    if z.size == 0:
        raise ValueError("no valid depth")
    lo = float(np.percentile(z, 0.5))
    edges = np.arange(lo - bin_size, lo + 0.5 + bin_size, bin_size)
    hist, edges = np.histogram(z, edges)
    big = np.flatnonzero((hist >= min_frac * z.size) & (hist >= 0.25 * hist.max()))
    k = int(big[0]) if big.size else int(hist.argmax())
    centre = 0.5 * (edges[k] + edges[k + 1])
    near = np.abs(z - centre) <= 0.005
    return float(np.median(z[near]))


def pixels_to_points(u: NDArray[np.number], v: NDArray[np.number], z: NDArray[np.floating],
                     K: NDArray[np.floating]) -> FloatArray:
    """Camera-frame points ``((u − cx)·z/fx, (v − cy)·z/fy, z)`` stacked on the last axis.

    For pixels already picked (columns ``u``, rows ``v``, depths ``z`` of any equal shape); the
    products are taken in this order so every caller gets the same bits.
    """
    return np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], -1)
