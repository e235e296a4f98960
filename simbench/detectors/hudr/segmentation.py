"""Classical instance segmentation of table-top objects from one RGB-D frame (no learning).

Yin et al. segment with UOIS (Xiang et al. 2020); no UOIS weights exist offline, so this
module stands in for it with a documented classical pipeline that sees only the
observation (never the simulator's masks):

1. **Table plane.** RANSAC (:func:`simbench.detectors.hudr.planes.ransac_plane`, t = 3 mm) on up to
   1500 valid depth points, refined by least squares on its inliers; the normal is turned
   toward the camera, so ``h(p) = n·p + d`` is the height above the table.
2. **Depth objects.** Valid pixels higher than ``min_height`` (10 mm; the D435 RMS error
   is ≈ z²·0.08 px/(f·b) ≈ 0.7 mm at 0.5 m, docs/robot.md) minus *edge* pixels: a depth jump
   of more than ``depth_jump`` (8 mm) to a 4-neighbour, or a Canny edge of the grey image
   (thresholds 40/120 on a 5×5 Gaussian blur), so touching objects at different heights
   or in different colours fall apart. 4-connected components of ≥ ``min_area`` pixels.
3. **Glass objects.** On glass the sensor mostly returns holes or the table behind it
   (docs/conventions.md), so such pixels are not above the table. A pixel is *glass evidence* when
   its depth is missing, or when it is not bright and unsaturated like the lit table top
   (grey value < ``table_grey`` = 235 on this table; shadows also pass this test) *and*
   ≥ ``hole_density`` (15 %) of its 15×15 neighbourhood has no depth (shadows have depth).
   The evidence, minus the large depth objects, is closed (7×7) and opened (5×5), then
   split at necks by a watershed of its distance transform (:func:`_split_blobs`: markers
   ≥ ``glass_min_radius`` = 14 px deep, so the thin stereo shadows beside opaque objects
   give none; cuts kept only where the saddle is < 0.6 × the shallower peak); parts with
   ≥ 25 % holes become glass instances. Small depth components (< 3·``min_area``) inside a
   glass region's 3-pixel dilation join it (the sensor's scattered true-surface readings).
4. Edge pixels removed in step 2 go back to the nearest instance within 3 pixels
   (distance transform), so instance masks are not eroded.
5. Parts of one object are merged (:func:`_merge_parts`): across a seam without depth jumps
   between similar chroma (a shading edge), or into a taller instance that encloses it
   (the inside of a cup below its rim).

Output: a label image (−1 background, 0…M−1 instances), the table plane and heights.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from simbench.detectors.hudr.planes import RANSAC_T, fit_plane_lsq, ransac_plane
from simbench.geometry.pointcloud import pixels_to_points

__all__ = ["SegmenterConfig", "Segmentation", "backproject", "fit_table", "segment"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SegmenterConfig:
    """Thresholds of the classical segmenter (metres, pixels, 8-bit grey levels)."""

    min_height: float = 0.010
    depth_jump: float = 0.008
    canny_low: int = 40
    canny_high: int = 120
    min_area: int = 150
    table_grey: int = 235
    hole_density: float = 0.15
    glass_hole_fraction: float = 0.25
    glass_min_radius: float = 14.0
    merge_smooth: float = 0.7
    merge_chroma: float = 12.0
    enclosed: float = 0.6
    table_samples: int = 1500


@dataclass(frozen=True)
class Segmentation:
    """Instance labels ``(H, W)`` int32 (−1 = none), table plane ``n·p + d`` (camera frame,
    ``n`` toward the camera), heights above the table ``(H, W)`` (0 where depth is missing),
    camera-frame points ``(H, W, 3)``, which instances came from glass evidence, and the
    depth-jump pixels (where the sensor's flying pixels are)."""

    labels: NDArray[np.int32]
    table_normal: FloatArray
    table_offset: float
    heights: FloatArray
    points: FloatArray
    glass: NDArray[np.bool_]
    depth_edges: NDArray[np.bool_]

    @property
    def n_instances(self) -> int:
        """Number of instances M."""
        return int(self.glass.size)


def backproject(depth: NDArray[np.float32], K: FloatArray) -> FloatArray:
    """Camera-frame points ``(H, W, 3)``: ``z·K⁻¹[u, v, 1]ᵀ`` (Yin et al., eq. 1); 0 where z = 0."""
    h, w = depth.shape
    z = np.asarray(depth, dtype=np.float64)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    return pixels_to_points(u, v, z, K)


def fit_table(points: FloatArray, rng: np.random.Generator,
              n_samples: int = 4000) -> tuple[FloatArray, float] | None:
    """Table plane ``(n, d)`` from valid points ``(N, 3)``: RANSAC (t = 3 mm) + LSQ on inliers.

    ``n`` is oriented toward the camera (the camera centre, the origin, has ``d > 0``).
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(P) < 50:
        return None
    sub = P[rng.choice(len(P), size=min(n_samples, len(P)), replace=False)]
    plane = ransac_plane(sub, rng)
    if plane is None:
        return None
    n, d = fit_plane_lsq(sub[plane.inliers])
    n, d = (n, d) if d > 0 else (-n, -d)
    Q = P[:: max(1, len(P) // 50000)]          # ≤ ~50k points for the final fit
    near = np.abs(Q @ n + d) < RANSAC_T
    n, d = fit_plane_lsq(Q[near])
    return (n, d) if d > 0 else (-n, -d)


def _depth_edges(depth: FloatArray, jump: float) -> NDArray[np.bool_]:
    """Pixels with a 4-neighbour more than ``jump`` away in depth (missing depth ignored)."""
    e = np.zeros(depth.shape, dtype=bool)
    for axis in (0, 1):
        a = np.diff(depth, axis=axis)
        both = (np.take(depth, range(depth.shape[axis] - 1), axis) > 0) & \
               (np.take(depth, range(1, depth.shape[axis]), axis) > 0)
        big = both & (np.abs(a) > jump)
        if axis == 0:
            e[:-1] |= big
            e[1:] |= big
        else:
            e[:, :-1] |= big
            e[:, 1:] |= big
    return e


def _components(mask: NDArray[np.bool_], min_area: int) -> tuple[NDArray[np.int32], int]:
    """4-connected components of ``mask`` with ≥ ``min_area`` pixels: labels 1…M, 0 elsewhere."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=4)
    keep = np.zeros(n, dtype=np.int32)
    big = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] >= min_area)
    big = big[big > 0]
    keep[big] = np.arange(1, big.size + 1)
    return keep[lab], int(big.size)


def _split_blobs(mask: NDArray[np.bool_], min_radius: float,
                 neck: float = 0.6) -> tuple[NDArray[np.int32], int]:
    """Blobs of ``mask`` split at their necks: watershed of the distance transform.

    Markers are the local maxima of the distance to the blob boundary (45×45 window, grown by 10 px) that
    are ≥ ``min_radius`` pixels deep, so thin strips (stereo shadows beside opaque objects,
    a few pixels wide) give no instance and touching round glasses fall apart at the neck.
    Returns labels 1…M (0 elsewhere) and M.
    """
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    peaks = (dist >= min_radius) & (dist >= ndimage.maximum_filter(dist, size=45) - 1e-3)
    peaks = cv2.dilate(peaks.astype(np.uint8), np.ones((21, 21), np.uint8)) > 0
    peaks &= dist >= min_radius
    n, markers = cv2.connectedComponents(peaks.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(mask.shape, np.int32), 0
    img = cv2.cvtColor((255 - np.clip(dist * 4, 0, 255)).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    markers = markers.astype(np.int32)
    markers[~mask] = n          # background marker, dropped below
    cv2.watershed(img, markers)
    lab = np.where(mask & (markers > 0) & (markers < n), markers, 0).astype(np.int32)
    # Keep a cut only at a real neck: merge neighbours whose saddle (the deepest point of
    # the watershed line between them) is ≥ neck × the shallower of their two peaks.
    peak = ndimage.maximum(dist, lab, np.arange(n + 1))
    parent = np.arange(n + 1)
    line = np.argwhere(markers == -1)
    for r, c in line:
        around = markers[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2].ravel()
        ids = np.unique(around[(around > 0) & (around < n)])
        for a, b in zip(ids[:-1], ids[1:]):
            if dist[r, c] >= neck * min(peak[a], peak[b]):
                ra, rb = _root(parent, int(a)), _root(parent, int(b))
                parent[ra] = rb
    root = np.array([_root(parent, i) for i in range(n + 1)])
    lab = root[lab].astype(np.int32)
    lab[(markers == -1) & mask] = 0
    _, lab = np.unique(lab, return_inverse=True)
    lab = lab.reshape(mask.shape).astype(np.int32)
    return lab, int(lab.max())


def _root(parent: NDArray[np.intp], a: int) -> int:
    """Union-find root of ``a`` (path halving)."""
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = int(parent[a])
    return a


def _first_members(labels: NDArray[np.int32], m: int) -> list[int]:
    """Relabel ``labels`` in place to 0…M'−1 (kept order); the old index of each new one."""
    present = np.flatnonzero(np.bincount(labels[labels >= 0].ravel(), minlength=m) > 0)
    remap = np.full(m, -1, dtype=np.int32)
    remap[present] = np.arange(present.size)
    labels[labels >= 0] = remap[labels[labels >= 0]]
    return [int(k) for k in present]


def _merge_parts(labels: NDArray[np.int32], z: FloatArray, h: FloatArray,
                 rgb: NDArray[np.uint8], cfg: SegmenterConfig) -> NDArray[np.int32]:
    """Merge the parts of one object that step 2 split.

    - *Smooth seam*: two instances whose shared 4-neighbour boundary is ≥ 20 pixels long,
      ≥ ``merge_smooth`` of it without a depth jump (< ``depth_jump``), and whose mean
      chroma (Lab a, b) differ by < ``merge_chroma``: one surface cut by a shading edge
      (a lying cylinder's cap and side).
    - *Enclosed*: an instance ≥ ``enclosed`` of whose 2-pixel outer ring belongs to one
      other, taller instance (the inside of a cup or bowl below its rim).
    """
    m = int(labels.max()) + 1
    if m <= 1:
        return labels
    idx = np.arange(m)
    flat = labels.ravel()
    on = flat >= 0
    area = np.bincount(flat[on], minlength=m).astype(np.float64)
    # Chroma (Lab a, b) of each instance's mean colour: only M colours are converted.
    mean_rgb = np.stack([np.bincount(flat[on], rgb[..., c].ravel()[on].astype(np.float64),
                                     minlength=m) for c in range(3)], 1)
    mean_rgb /= np.maximum(area, 1)[:, None]
    lab = cv2.cvtColor(mean_rgb.astype(np.float32)[:, None] / 255.0, cv2.COLOR_RGB2LAB)[:, 0]
    chroma = lab[:, 1:].astype(np.float64)
    mean_h = np.bincount(flat[on], h.ravel()[on], minlength=m) / np.maximum(area, 1)
    parent = idx.copy()

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    seam_n = np.zeros((m, m))
    seam_smooth = np.zeros((m, m))
    for a, b, za, zb in ((labels[:, :-1], labels[:, 1:], z[:, :-1], z[:, 1:]),
                         (labels[:-1], labels[1:], z[:-1], z[1:])):
        pair = (a >= 0) & (b >= 0) & (a != b)
        i, j = a[pair], b[pair]
        smooth = (za[pair] > 0) & (zb[pair] > 0) & (np.abs(za[pair] - zb[pair]) < cfg.depth_jump)
        np.add.at(seam_n, (i, j), 1)
        np.add.at(seam_smooth, (i, j), smooth)
    seam_n += seam_n.T
    seam_smooth += seam_smooth.T
    ii, jj = np.nonzero(np.triu(seam_n >= 20))
    for i, j in zip(ii, jj):
        if (seam_smooth[i, j] >= cfg.merge_smooth * seam_n[i, j]
                and np.linalg.norm(chroma[i] - chroma[j]) < cfg.merge_chroma):
            parent[find(int(i))] = find(int(j))
    for i in range(m):
        mask = (labels == i).astype(np.uint8)
        ring = (cv2.dilate(mask, np.ones((5, 5), np.uint8)) > 0) & (mask == 0)
        owners = labels[ring]
        if owners.size == 0:
            continue
        counts = np.bincount(owners[owners >= 0], minlength=m)
        o = int(counts.argmax())
        if o != i and counts[o] >= cfg.enclosed * owners.size and mean_h[o] > mean_h[i]:
            parent[find(i)] = find(o)
    root = np.array([find(i) for i in range(m)], dtype=np.int32)
    return np.where(labels >= 0, root[np.maximum(labels, 0)], -1).astype(np.int32)


def segment(rgb: NDArray[np.uint8], depth: NDArray[np.float32], K: FloatArray,
            rng: np.random.Generator, cfg: SegmenterConfig = SegmenterConfig()) -> Segmentation | None:
    """Instance segmentation of one frame (see the module docstring); None without a table."""
    z = np.where(np.isfinite(depth), depth, 0.0).astype(np.float64)
    valid = z > 0
    P = backproject(z.astype(np.float32), K)
    table = fit_table(P[valid], rng, cfg.table_samples)
    if table is None:
        return None
    n, d = table
    h = np.where(valid, P @ n + d, 0.0)
    # ITU-R BT.601 luma, as cv2.COLOR_RGB2GRAY (cv2's threaded colour conversion is slow on
    # a busy machine).
    grey = np.clip(np.asarray(rgb, np.float32) @ np.float32([0.299, 0.587, 0.114]) + 0.5,
                   0, 255).astype(np.uint8)
    jumps = _depth_edges(z, cfg.depth_jump)
    edges = jumps | (cv2.Canny(cv2.GaussianBlur(grey, (5, 5), 0), cfg.canny_low, cfg.canny_high) > 0)
    above = valid & (h > cfg.min_height)
    dep_lab, n_dep = _components(above & ~edges, cfg.min_area)

    # Glass evidence: holes, or non-table colour next to many holes.
    holes = ~valid
    density = cv2.blur(holes.astype(np.float32), (15, 15))
    evidence = holes | ((grey < cfg.table_grey) & (density >= cfg.hole_density))
    small = np.isin(dep_lab, np.flatnonzero(
        np.bincount(dep_lab.ravel(), minlength=n_dep + 1) < 3 * cfg.min_area))
    big_dep = (dep_lab > 0) & ~small
    evidence &= ~big_dep
    evidence = cv2.morphologyEx(evidence.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((7, 7), np.uint8))
    evidence = cv2.morphologyEx(evidence, cv2.MORPH_OPEN, np.ones((5, 5), np.uint8)) > 0
    evidence &= ~big_dep
    gl_lab, n_gl = _split_blobs(evidence, cfg.glass_min_radius)
    hole_frac = ndimage.mean(holes, gl_lab, np.arange(1, n_gl + 1)) if n_gl else np.zeros(0)
    gl_ok = np.concatenate([[False], np.asarray(hole_frac) >= cfg.glass_hole_fraction])
    gl_lab = np.where(gl_ok[gl_lab], gl_lab, 0)

    labels = np.full(z.shape, -1, dtype=np.int32)
    glass_flags: list[bool] = []
    # Glass instances absorb the small depth components inside their 3-pixel dilation.
    grown = cv2.dilate(gl_lab.astype(np.float32), np.ones((7, 7), np.uint8)).astype(np.int32)
    absorbed = np.zeros(n_dep + 1, dtype=bool)
    for g in np.flatnonzero(gl_ok):
        region = gl_lab == g
        inside = np.unique(dep_lab[(grown == g) & small & (dep_lab > 0)])
        absorbed[inside] = True
        region |= np.isin(dep_lab, inside)
        labels[region] = len(glass_flags)
        glass_flags.append(True)
    for c in range(1, n_dep + 1):
        if absorbed[c]:
            continue
        m = dep_lab == c
        labels[m] = len(glass_flags)
        glass_flags.append(False)

    # Give the removed edge pixels (above the table) back to the nearest instance.
    if glass_flags:
        lost = above & edges & (labels < 0)
        dist, (ri, ci) = ndimage.distance_transform_edt(labels < 0, return_indices=True)
        take = lost & (dist <= 3)
        labels[take] = labels[ri[take], ci[take]]
        labels = _merge_parts(labels, z, h, rgb, cfg)
    glass_flags = [glass_flags[k] for k in _first_members(labels, len(glass_flags))]
    return Segmentation(labels=labels, table_normal=n, table_offset=float(d), heights=h,
                        points=P, glass=np.asarray(glass_flags, dtype=bool), depth_edges=jumps)
