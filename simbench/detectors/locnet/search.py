"""Feasible grasp search of Chu et al. (§2.3, §4.1): network outputs → filtered 6-DoF grasps.

Given the location heatmap ``P(u, v)`` and the per-pixel view-angle probabilities
``Q_c(u, v)`` (c = v·A + a) on the low-res grid:

1. **locations** (:func:`heatmap_peaks`): pixels with ``P ≥ threshold`` that are the maximum
   of their ``window × window`` neighbourhood (the paper thresholds the heatmap, then NMS),
   best ``num_locations`` first;
2. **gripper point** (:func:`gripper_points`): the location's full-res block centre
   back-projected with the median of the valid noisy depth in the block (or, if the block
   has none, in the 3×3 blocks around it): ``p = z K⁻¹[u, v, 1]ᵀ``;
3. **rotations**: the ``rotations_per_location`` most probable classes with
   ``Q_c ≥ min_class_ratio · max_c Q_c`` (so at least the best one); class ``c`` → approach
   ``a = −u_v`` (``u_v`` the v-th of V Fibonacci view points) and in-plane angle
   ``θ = a·π/A`` (:func:`simbench.detectors.locnet.targets.class_rotations`, the binning of the
   training targets inverted);
4. **samples** (§4.1): widths 0.01 … 0.10 m in 0.01 steps clipped to the 2F-85's 0.085
   (so 0.01 … 0.08, 0.085), gripper point moved along its viewing ray to depth
   ``z + δ``, δ ∈ {−0.02, −0.01, 0, 0.01, 0.02} m (“0.02 m above to 0.02 m below”);
   fingertips reach ``t + depth·x`` with a fixed ``depth`` = 0.03 m (the paper does not
   sample it; 0.03 is inside GraspNet's 0.01–0.04 label depths);
5. **filters**: collision — :func:`simbench.geometry.gripper.collision_free` of the swept 2F-85
   box model against the observed cloud and the estimated table plane, twice: fingers at
   exactly ``±width/2`` (GraspNet's convention: the width is the opening the fingers start
   from, as in the labels and the AP gripper) and pre-shaped to ``width + 0.02`` (what the
   simbench executor opens to before approaching);
   empty grasp — fewer than ``min_points`` cloud points between the pads
   (:func:`simbench.geometry.gripper.points_between_fingers`). Of a (location, rotation)'s
   surviving samples the one nearest the observed surface (smallest ``|δ|``, then the
   smallest width) is kept (the paper's assumption that the gripper point lies near the
   partial-view cloud), scored ``P · Q_c / max_c' Q_c'`` (a location's best class scores P);
6. grasp NMS 3 cm / 30° (GraspNet-1Billion's GPNMS;
   :func:`simbench.geometry.antipodal.grasp_nms`), best ``top_k``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter
from scipy.spatial import cKDTree

from simbench.api.grasps import GraspSet
from simbench.detectors.locnet.targets import class_rotations
from simbench.geometry.antipodal import grasp_nms, to_camera_graspset
from simbench.geometry.gripper import DEFAULT_GEOMETRY, collision_free, points_between_fingers
from simbench.geometry.pointcloud import estimate_table_height, pixels_to_points, voxel_downsample

__all__ = ["SearchParams", "feasible_grasp_search", "gripper_points", "heatmap_peaks",
           "observed_cloud"]

FloatArray = NDArray[np.float64]
_AT_WIDTH = replace(DEFAULT_GEOMETRY, clearance=0.0)   # fingers at exactly ±width/2
ClassProbFn = Callable[[NDArray[np.intp], NDArray[np.intp]], NDArray[np.floating]]


def _paper_widths() -> tuple[float, ...]:
    """0.01 … 0.10 m by 0.01 (Chu et al. §4.1), clipped to the 2F-85 stroke 0.085, deduplicated."""
    return tuple(sorted({round(min(0.01 * k, DEFAULT_GEOMETRY.max_opening), 4) for k in range(1, 11)}))


@dataclass(frozen=True)
class SearchParams:
    """Knobs of the search (module docstring; paper numbers marked)."""

    num_locations: int = 48
    threshold: float = 0.15
    window: int = 3
    rotations_per_location: int = 4
    min_class_ratio: float = 0.2
    widths: tuple[float, ...] = _paper_widths()                   # Chu et al. §4.1
    offsets: tuple[float, ...] = (-0.02, -0.01, 0.0, 0.01, 0.02)  # Chu et al. §4.1
    depth: float = 0.03
    min_points: int = 5
    voxel: float = 0.004
    nms_dist: float = 0.03       # GraspNet-1Billion GPNMS
    nms_angle_deg: float = 30.0  # GraspNet-1Billion GPNMS
    top_k: int = 50


def heatmap_peaks(prob: NDArray[np.floating], k: int, threshold: float,
                  window: int = 3) -> tuple[NDArray[np.intp], NDArray[np.intp], FloatArray]:
    """Rows ``v``, columns ``u`` and values of the ≤ k best local maxima ≥ ``threshold``."""
    p = np.asarray(prob, dtype=np.float64)
    peak = (p >= maximum_filter(p, size=window, mode="nearest")) & (p >= threshold)
    v, u = np.nonzero(peak)
    order = np.argsort(-p[v, u], kind="stable")[:k]
    return v[order], u[order], p[v[order], u[order]]


def gripper_points(depth: NDArray[np.floating], K: FloatArray, v: NDArray[np.intp],
                   u: NDArray[np.intp], scale: int) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Camera-frame gripper points ``(N, 3)`` of low-res pixels and whether each has depth."""
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0)
    H, W = d.shape
    out = np.zeros((len(v), 3))
    ok = np.zeros(len(v), dtype=bool)
    for i, (r, c) in enumerate(zip(v, u)):
        for grow in (0, 1):
            r0, c0 = max((r - grow) * scale, 0), max((c - grow) * scale, 0)
            blk = d[r0:min((r + 1 + grow) * scale, H), c0:min((c + 1 + grow) * scale, W)]
            z = blk[blk > 0]
            if z.size:
                break
        if not z.size:
            continue
        zm = float(np.median(z))
        uc, vc = (c + 0.5) * scale - 0.5, (r + 0.5) * scale - 0.5
        out[i] = [(uc - K[0, 2]) * zm / K[0, 0], (vc - K[1, 2]) * zm / K[1, 1], zm]
        ok[i] = True
    return out, ok


def observed_cloud(depth: NDArray[np.floating], K: FloatArray, world_T_cam: FloatArray,
                   voxel: float) -> tuple[FloatArray, float] | None:
    """World points above the table (voxel-downsampled) and the table height, or None."""
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64), nan=0.0, posinf=0.0)
    v, u = np.nonzero(d > 0)
    if v.size < 50:
        return None
    z = d[v, u]
    P = pixels_to_points(u, v, z, K)
    T = np.asarray(world_T_cam, dtype=np.float64)
    P = P @ T[:3, :3].T + T[:3, 3]
    table_z = estimate_table_height(P[:, 2])
    P = P[P[:, 2] > table_z + 0.005]
    if len(P) < 10:
        return None
    return P[voxel_downsample(P, voxel)], table_z


def feasible_grasp_search(depth: NDArray[np.floating], K: FloatArray, world_T_cam: FloatArray,
                          loc_prob: NDArray[np.floating], class_prob_at: ClassProbFn,
                          num_views: int, num_angles: int, scale: int,
                          params: SearchParams = SearchParams()) -> GraspSet:
    """Grasps (camera frame) from the heatmap and view-angle outputs (module docstring).

    ``class_prob_at(v, u)`` returns the ``(N, V·A)`` class probabilities at low-res pixels.
    """
    K = np.asarray(K, dtype=np.float64)
    T = np.asarray(world_T_cam, dtype=np.float64)
    cloud = observed_cloud(depth, K, T, params.voxel)
    if cloud is None:
        return GraspSet.empty()
    pts, table_z = cloud
    v, u, p_loc = heatmap_peaks(loc_prob, params.num_locations, params.threshold, params.window)
    gp, ok = gripper_points(depth, K, v, u, scale)
    v, u, p_loc, gp = v[ok], u[ok], p_loc[ok], gp[ok]
    if len(v) == 0:
        return GraspSet.empty()
    Q = np.asarray(class_prob_at(v, u), dtype=np.float64)                # (N, C)
    r = min(params.rotations_per_location, Q.shape[1])
    top = np.argsort(-Q, axis=1, kind="stable")[:, :r]                   # (N, r)
    q_top = np.take_along_axis(Q, top, 1)
    q_rel = q_top / np.maximum(q_top[:, :1], 1e-12)
    keep = (q_rel >= params.min_class_ratio) | (np.arange(r) == 0)[None]
    li, ri = np.nonzero(keep)                                            # (location, rank) pairs
    cls = top[li, ri]
    score = p_loc[li] * q_rel[li, ri]
    R_cam = class_rotations(cls, num_views, num_angles)
    # Samples: (pair, offset, width), offsets nearest the surface first (selection order).
    off = np.asarray(sorted(params.offsets, key=lambda o: (abs(o), -o)), dtype=np.float64)
    wid = np.asarray(params.widths, dtype=np.float64)
    n, no, nw = len(cls), len(off), len(wid)
    base = gp[li]                                                        # (n, 3)
    t_cam = base[:, None, :] * (1.0 + off[None, :, None] / base[:, None, 2:3])   # (n, no, 3)
    t_w = np.repeat(t_cam @ T[:3, :3].T + T[:3, 3], nw, axis=1).reshape(-1, 3)
    R_w = np.einsum("ij,njk->nik", T[:3, :3], R_cam)
    poses = np.tile(np.eye(4), (n * no * nw, 1, 1))
    poses[:, :3, :3] = np.repeat(R_w, no * nw, axis=0)
    poses[:, :3, 3] = t_w
    widths = np.tile(wid, n * no)
    tree = cKDTree(pts)
    feasible = collision_free(pts, poses, widths, params.depth, table_z, tree=tree)
    idx = np.flatnonzero(feasible)
    feasible[idx] = collision_free(pts, poses[idx], widths[idx], params.depth, table_z,
                                   geometry=_AT_WIDTH, tree=tree)
    idx = np.flatnonzero(feasible)
    if idx.size:
        inside = points_between_fingers(pts, poses[idx], widths[idx], params.depth, tree=tree)
        feasible[idx[inside < params.min_points]] = False
    feasible = feasible.reshape(n, no * nw)
    has = feasible.any(axis=1)
    if not has.any():
        return GraspSet.empty()
    pick = np.flatnonzero(has) * (no * nw) + feasible[has].argmax(axis=1)   # first = nearest, tightest
    s = score[has]
    sel = grasp_nms(poses[pick, :3, :3], poses[pick, :3, 3], s, params.nms_dist,
                    params.nms_angle_deg, params.top_k)
    pick = pick[sel]
    return to_camera_graspset(T, poses[pick, :3, :3], poses[pick, :3, 3], s[sel], widths[pick],
                              np.full(len(pick), params.depth), -1, DEFAULT_GEOMETRY.pad_width)
