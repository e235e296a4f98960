"""Missing depth as possible matter: fill small holes with the nearest surrounding depth.

A depth camera reports no depth (0) where it could not match — on glass most of all (35 % of
a transparent object's pixels in :mod:`simbench.sensing.noise_transparent`; ClearGrasp,
Sajjan et al. 2020), at specular highlights and in stereo shadows beside edges. A collision
check on the valid points alone treats those pixels as empty space, so a finger planned
through the unseen glass looks free. :func:`fill_holes` gives each hole pixel the depth
nearest to the camera among the valid pixels around it — the conservative guess that the
hole holds the foreground surface next to it (a grey-scale erosion restricted to holes):

    d_{k+1}(p) = d_k(p)                       if d_k(p) > 0
               = min_{q ∈ N₃ₓ₃(p), d_k(q)>0} d_k(q)   otherwise,

iterated ``max_px`` times, so a hole is closed from its rim inwards up to ``max_px`` pixels
deep; wider missing regions (out of range, a wall of glass) keep their centre missing.
:func:`local_hole_share` says how much depth is missing around a point: high on glass, low
beside an opaque edge, whose only holes are a thin stereo shadow; :func:`fill_dense_holes`
fills only where that share is high (the ``ga_grasp`` network's input).
:func:`finger_blind_share` says how much of a grasp's finger sweep the camera cannot see:
the share of the swept fingers' volume whose pixels have no depth, where a finger may meet
glass that neither the filled cloud nor the collision check knows of.
"""
from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry, gripper_boxes

__all__ = ["fill_dense_holes", "fill_holes", "finger_blind_share", "hole_share_map", "local_hole_share"]


def fill_holes(depth: NDArray[np.floating], max_px: int) -> NDArray[np.float32]:
    """``depth`` (H, W; 0/NaN = missing) with holes filled up to ``max_px`` pixels from a rim."""
    d = np.asarray(depth, dtype=np.float32)
    if d.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {d.shape}")
    if max_px < 0:
        raise ValueError(f"max_px must be >= 0, got {max_px}")
    far = np.float32(np.inf)
    cur = np.where(np.isfinite(d) & (d > 0), d, far)
    kernel = np.ones((3, 3), np.uint8)
    for _ in range(max_px):
        hole = cur == far
        if not hole.any():
            break
        # cv2.erode is the 3×3 minimum; inf (missing) never wins against a valid neighbour.
        cur = np.where(hole, cv2.erode(cur, kernel, borderType=cv2.BORDER_REPLICATE), cur)
    return np.where(cur == far, 0.0, cur).astype(np.float32)


def hole_share_map(valid: NDArray[np.bool_], window_px: int = 31) -> NDArray[np.float32]:
    """(H, W) share of missing pixels in the ``window_px`` square around each pixel."""
    return cv2.blur((~np.asarray(valid, dtype=bool)).astype(np.float32), (window_px, window_px),
                    borderType=cv2.BORDER_REPLICATE)


def fill_dense_holes(depth: NDArray[np.floating], max_px: int, min_share: float,
                     window_px: int = 31,
                     filled: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
    """:func:`fill_holes`, but only holes where at least ``min_share`` of the ``window_px``
    square around them lacks depth: blotchy glass, not the thin stereo shadow or dropout
    speckle of an opaque scene (which the sensor model puts in every training frame too).
    ``filled``: ``fill_holes(depth, max_px)`` when the caller has it already.
    """
    d = np.asarray(depth, dtype=np.float32)
    valid = np.isfinite(d) & (d > 0)
    if filled is None:
        filled = fill_holes(d, max_px)
    if min_share <= 0:
        return filled
    keep = valid | (hole_share_map(valid, window_px) >= min_share)
    return np.where(keep, filled, 0.0).astype(np.float32)


def _pixels(K: NDArray[np.floating], p: NDArray[np.float64], shape: tuple[int, ...]
            ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
    """Pixel column, row and in-image flag of camera-frame points ``p`` (..., 3).

    Pinhole ``u = fx·x/z + cx`` as ``sensing.camera.Intrinsics.project``; not imported from
    there: it pulls in MuJoCo, and detectors must not. Points behind the camera are out.
    """
    Kd = np.asarray(K, dtype=np.float64)
    z = np.where(p[..., 2] > 1e-6, p[..., 2], np.nan)
    with np.errstate(invalid="ignore"):
        u = np.rint(Kd[0, 0] * p[..., 0] / z + Kd[0, 2])
        v = np.rint(Kd[1, 1] * p[..., 1] / z + Kd[1, 2])
        ok = np.isfinite(u) & np.isfinite(v) & (u >= 0) & (u < shape[1]) & (v >= 0) & (v < shape[0])
    return np.where(ok, u, 0).astype(np.intp), np.where(ok, v, 0).astype(np.intp), ok


def finger_blind_share(valid: NDArray[np.bool_], K: NDArray[np.floating], world_T_cam: NDArray[np.floating],
                       poses_world: NDArray[np.floating], widths: NDArray[np.floating],
                       depths: NDArray[np.floating], sweep: float = 0.10, samples: int = 5,
                       geometry: GripperGeometry = DEFAULT_GEOMETRY) -> NDArray[np.float64]:
    """``(N,)`` share of each grasp's two swept finger boxes that the camera sees no depth in.

    The finger boxes (:func:`simbench.geometry.gripper.gripper_boxes` at the pre-shaped
    opening, extended ``sweep`` back along the approach, as the collision check sweeps them)
    are sampled on a ``samples``³ grid of cell centres each; a sample counts as blind when its
    pixel has no depth (``~valid``), so the surface on that ray is unknown and may lie in the
    finger's way. Samples outside the image count as seen (no evidence either way).
    """
    P = np.asarray(poses_world, dtype=np.float64).reshape(-1, 4, 4)
    if len(P) == 0:
        return np.zeros(0)
    c, h = gripper_boxes(widths, depths, geometry, sweep)
    g = (2 * np.arange(samples) + 1) / samples - 1
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    local = c[:, :2, None, :] + grid[None, None] * h[:, :2, None, :]  # (N, 2 fingers, G, 3)
    world = np.einsum("nij,nfgj->nfgi", P[:, :3, :3], local) + P[:, None, None, :3, 3]
    T = np.asarray(world_T_cam, dtype=np.float64)
    u, v, ok = _pixels(K, (world - T[:3, 3]) @ T[:3, :3], valid.shape)
    blind = ok & ~np.asarray(valid, dtype=bool)[v, u]
    return blind.reshape(len(P), -1).mean(axis=1)


def local_hole_share(valid: NDArray[np.bool_], K: NDArray[np.floating], points_cam: NDArray[np.floating],
                     window_px: int = 31, share: NDArray[np.floating] | None = None) -> NDArray[np.float64]:
    """``(N,)`` share of missing pixels in the ``window_px`` square around each point's image.

    Glass loses about a third of its pixels in blobs, an opaque edge only a thin stereo
    shadow, so the share tells failed depth on a surface from an edge's shadow. The default
    31 px is 2.7 cm at the observation pose's ~0.55 m (fx ≈ 616 px at 640 × 480): about the
    size of a grasped glass's cross-section. Points behind the camera or outside the image
    get 0. ``share``: ``hole_share_map(valid, window_px)`` when the caller has it already.
    """
    if share is None:
        share = hole_share_map(valid, window_px)
    u, v, ok = _pixels(K, np.asarray(points_cam, dtype=np.float64).reshape(-1, 3), valid.shape)
    return np.where(ok, share[v, u], 0.0).astype(np.float64)
