"""Antipodal: classical antipodal grasp detector on the single-view depth cloud.

Source: the GPD / Dex-Net 2.0 sample-then-test family, antipodal test of Nguyen 1988
(docs/references.md: GPD, Dex-Net 2.0, Nguyen 1988).
Inputs: ``obs.depth``, ``obs.K`` and ``obs.world_T_cam`` only (no RGB); not privileged.
Simplified: reproduces neither paper: no learned candidate ranking, an analytic score instead.
Weights and card: none (no learning); docs/detectors/antipodal.md.

Pipeline:

1. back-project the depth (0 = invalid) to a world cloud; normals from the depth image with
   the stencil of :func:`simbench.geometry.pointcloud.normals_from_depth`, evaluated only at
   the pixels kept after step 2 (:func:`pixel_normals`);
2. table: the lowest well-populated 2 mm bin of world z (the table is horizontal and is the
   lowest large plane), refined by the median of z within ±5 mm; points < 1 cm above it
   are dropped; the rest is voxel-downsampled (4 mm) and cleared of isolated points
   (flying pixels: fewer than 5 neighbours within 1 cm);
3. candidates (GPD, ten Pas et al. 2017: grasp frames searched around sampled points):
   ``n_seeds`` = 200 points drawn with the ``reset`` seed; at each, approaches straight down
   (12 closing angles over 180°) and tilted 20° toward 4 azimuths (6 angles each), pad
   centres 2 and 3 cm below the first surface (less when the table is closer); nearby
   seeds giving the same grasp (frame, depth, 4 mm cell) are merged;
4. contacts under the single-view *extrusion* assumption (the camera sees tops; what is
   seen continues down along the approach): in the finger footprint
   ``|y'| ≤ 42.5 mm, |z'| ≤ 11 mm`` the points above the fingertip plane give the contacts
   ``y'_max``, ``y'_min`` (width ∈ [5, 80] mm, window edges untouched); the footprint,
   which is the space between the fingers from the first surface down to the fingertips,
   must hold ≥ 8 points (no empty grasps);
5. antipodality per side (friction cone μ = 0.5, Nguyen 1988): in-plane angle ``φ`` of the
   silhouette (slope of the per-z-bin extreme ``y'`` against ``z'``) and out-of-plane tilt
   ``ψ`` of the contact surface (mean depth normal of the extreme band; a band whose normals
   face the camera is a top edge above a wall: ``ψ = 0``); ``cos φ · cos ψ ≥ cos(atan μ)``;
6. :func:`simbench.geometry.gripper.collision_free` against the cloud (the target's points
   included, the closing region is not part of the gripper) and the table plane;
7. score = antipodality · verticality · height · clearance · opening margin; grasp NMS
   3 cm / 30° (GraspNet-1Billion), top ``top_k``.

On glass the depth is missing or shows the table behind it, so this detector misses
transparent objects: that is the gap the benchmark measures.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.geometry.antipodal import (
    approach_directions,
    grasp_nms,
    grasp_rotations,
    to_camera_graspset,
)
from simbench.geometry.gripper import (
    DEFAULT_GEOMETRY,
    GripperGeometry,
    collision_free,
    lowest_fingertip_z,
)
from simbench.geometry.pointcloud import estimate_table_height, pixels_to_points, voxel_downsample
from simbench.geometry.pointcloud import normals_at_pixels as pixel_normals

__all__ = ["AntipodalConfig", "AntipodalDetector", "pixel_normals"]

FloatArray = NDArray[np.float64]
HALF_WINDOW = 0.0425


@dataclass(frozen=True)
class AntipodalConfig:
    """Options of :class:`AntipodalDetector` (``antipodal[key=value;...]``)."""

    n_seeds: int = option(200, "seed points sampled per frame")
    n_angles: int = option(12, "closing angles per vertical approach")
    n_tilted_angles: int = option(6, "closing angles per tilted approach")
    tilts_deg: tuple[float, ...] = option((20.0,), "tilts of the non-vertical approaches (deg)")
    n_azimuths: int = option(4, "azimuths per tilt")
    pad_depths: tuple[float, ...] = option((0.02, 0.03), "finger-pad depths below the seed point tried (m)")
    mu: float = option(0.5, "friction coefficient of the antipodal cone test")
    voxel: float = option(0.004, "voxel size of the down-sampled cloud (m)")
    neighbours: int = option(1024, "most cloud points examined around a seed")
    top_k: int = option(100, "grasps returned, best first")
    seed: int = option(0, "extra sampling seed mixed into the episode's (0: the episode's alone)")
    geometry: GripperGeometry = option(DEFAULT_GEOMETRY, "finger and palm geometry of the 2F-85")


@register("antipodal")
class AntipodalDetector(Detector):
    """Classical antipodal sampling on the depth cloud (GPD / Dex-Net style, no learning)."""

    Config = AntipodalConfig

    def __init__(self, config: AntipodalConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(AntipodalConfig, config, options, "antipodal")
        n_seeds, n_angles, n_tilted_angles = cfg.n_seeds, cfg.n_angles, cfg.n_tilted_angles
        tilts_deg, n_azimuths, pad_depths, mu = cfg.tilts_deg, cfg.n_azimuths, cfg.pad_depths, cfg.mu
        voxel, neighbours, top_k, seed, geometry = cfg.voxel, cfg.neighbours, cfg.top_k, cfg.seed, cfg.geometry
        self.n_seeds = n_seeds
        dirs = approach_directions(tilts_deg, n_azimuths)
        self.rotations = np.concatenate([grasp_rotations(dirs[:1], n_angles),
                                         grasp_rotations(dirs[1:], n_tilted_angles)])
        self.tilt_cos = -self.rotations[:, 2, 0]
        self.pad_depths = np.asarray(pad_depths, dtype=np.float64)
        self.mu = mu
        self.voxel = voxel
        self.neighbours = neighbours
        self.top_k = top_k
        self.geometry = geometry
        self.width_margin = 0.002
        self.fingertip_clearance = 0.008
        self.seed = seed
        self.reset(0)

    def reset(self, seed: int) -> None:
        """Re-seed the point sampler with the episode's seed (one stream per episode).

        A nonzero ``seed`` option is mixed in, so ``antipodal[seed=K]`` plays the same episodes
        with another sampling stream (two seeds of one detector pair in ``simbench compare``);
        the default 0 is the episode's seed alone.
        """
        self._rng = np.random.default_rng(seed if self.seed == 0 else (seed, self.seed))

    # ------------------------------------------------------------------ pipeline
    def detect(self, obs: Observation) -> GraspSet:
        cloud = self._cloud(obs)
        if cloud is None:
            return GraspSet.empty()
        pts, nrm, table_z = cloud
        tree = cKDTree(pts)
        seeds = self._rng.choice(len(pts), size=min(self.n_seeds, len(pts)), replace=False)
        tree_xy = cKDTree(pts[:, :2])
        parts = [self._evaluate(pts, nrm, tree_xy, seeds[s:s + 16], table_z)
                 for s in range(0, len(seeds), 16)]
        C = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        if len(C["width"]) == 0:
            return GraspSet.empty()
        poses = np.tile(np.eye(4), (len(C["width"]), 1, 1))
        poses[:, :3, :3], poses[:, :3, 3] = C["R"], C["t"]
        free = collision_free(pts, poses, C["width"], C["depth"], table_z,
                              geometry=self.geometry, tree=tree)
        k = np.flatnonzero(free)
        if k.size == 0:
            return GraspSet.empty()
        fat = replace(self.geometry, finger_thickness=self.geometry.finger_thickness + 0.01,
                      finger_width=self.geometry.finger_width + 0.02)
        roomy = collision_free(pts, poses[k], C["width"][k], C["depth"][k], table_z + 0.005,
                               geometry=fat, tree=tree)
        score = C["quality"][k] * np.where(roomy, 1.0, 0.85)
        sel = grasp_nms(C["R"][k], C["t"][k], score, 0.03, 30.0, self.top_k)
        k = k[sel]
        return to_camera_graspset(obs.world_T_cam, C["R"][k], C["t"][k], score[sel],
                                  C["width"][k], C["depth"][k], -1, self.geometry.pad_width)

    def _cloud(self, obs: Observation) -> tuple[FloatArray, FloatArray, float] | None:
        """Downsampled world points above the table, their world normals, and the table z."""
        depth = np.asarray(obs.depth)
        valid = np.isfinite(depth) & (depth > 0)
        if valid.sum() < 50:
            return None
        T = np.asarray(obs.world_T_cam, dtype=np.float64)
        rows, cols = np.nonzero(valid)
        K = np.asarray(obs.K, dtype=np.float64)
        z = depth[rows, cols].astype(np.float64)
        P = pixels_to_points(cols, rows, z, K)
        P = P @ T[:3, :3].T + T[:3, 3]
        table_z = estimate_table_height(P[:, 2])
        above = P[:, 2] > table_z + 0.01
        if above.sum() < 20:
            return None
        P, rows, cols = P[above], rows[above], cols[above]
        keep = voxel_downsample(P, self.voxel)
        P, rows, cols = P[keep], rows[keep], cols[keep]
        N = pixel_normals(depth.astype(np.float64), K, rows, cols) @ T[:3, :3].T
        # Radius outlier removal: flying pixels at depth edges have few neighbours (a surface
        # at the voxel spacing has ~20 within 2.5 voxels).
        dense = cKDTree(P).query_ball_point(P, 2.5 * self.voxel, return_length=True) >= 5
        if dense.sum() < 20:
            return None
        return P[dense], N[dense], table_z

    def _neighbourhoods(self, pts: FloatArray, tree_xy: cKDTree,
                        seeds: NDArray[np.intp]) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
        """Padded index sets ``(S, K)`` + mask of the points that can enter a seed's footprint.

        The footprint (``|y'| ≤ 42.5``, ``|z'| ≤ 11`` mm) turns about the approach line through
        the seed, so it stays in the vertical column of radius 44 mm around the seed (50 mm
        with slack for 20° tilts); only points at most 5 cm below the seed can be above the
        fingertip plane (the first surface is at or above the seed). At most ``neighbours``
        per seed are kept, the highest first.
        """
        lists = tree_xy.query_ball_point(pts[seeds, :2], 0.05)
        rows = []
        for s, idx in zip(seeds, lists):
            idx = np.asarray(idx, dtype=np.intp)
            idx = idx[pts[idx, 2] >= pts[s, 2] - 0.05]
            if idx.size > self.neighbours:
                idx = idx[np.argsort(-pts[idx, 2], kind="stable")[:self.neighbours]]
            rows.append(idx)
        k = max(max(len(r) for r in rows), 1)
        nb = np.zeros((len(rows), k), dtype=np.intp)
        have = np.zeros((len(rows), k), dtype=bool)
        for i, r in enumerate(rows):
            nb[i, :len(r)], have[i, :len(r)] = r, True
        return nb, have

    def _evaluate(self, pts: FloatArray, nrm: FloatArray, tree_xy: cKDTree, seeds: NDArray[np.intp],
                  table_z: float) -> dict[str, FloatArray]:
        """Grasp candidates around ``seeds``: all frames × depths, filtered, scored.

        Stage 1 (every seed × frame × depth, float32): first surface, fingertip level,
        footprint contacts and width. Stage 2 (survivors only): antipodality per side.
        """
        g = self.geometry
        R = self.rotations                                             # (A, 3, 3)
        nb, have = self._neighbourhoods(pts, tree_xy, seeds)          # (S, K)
        rel = (pts[nb] - pts[seeds][:, None]).astype(np.float32)       # (S, K, 3) world
        # Neighbours in every grasp frame, one coordinate at a time: x'_(s,a,k) = R_a[:, 0] · rel_(s,k),
        # each an (A, 3) x (3, K) product per seed, contiguous (S, A, K).
        relT = np.ascontiguousarray(rel.transpose(0, 2, 1))           # (S, 3, K)
        R32 = R.astype(np.float32)
        x, y, z = (np.matmul(np.ascontiguousarray(R32[:, :, c]), relT) for c in range(3))
        S, A, K = x.shape
        strip = have[:, None] & (np.abs(z) <= g.pad_width / 2) & (np.abs(y) <= HALF_WINDOW)
        # The strip points (about a fifth of S x A x K), one row each, grouped by their
        # (seed, frame) segment: np.flatnonzero is row-major.
        idx = np.flatnonzero(strip)
        seg = idx // K
        xs, ys, zs = x.ravel()[idx], y.ravel()[idx], z.ravel()[idx]
        count = np.bincount(seg, minlength=S * A)
        starts = np.cumsum(count) - count
        filled = np.flatnonzero(count)
        xtop = np.full(S * A, np.inf)
        if idx.size:
            xtop[filled] = np.minimum.reduceat(xs, starts[filled])
        xtop = xtop.reshape(S, A)                                      # first surface
        # Table-safe pad-centre depths (approach line through the seed).
        a_z = R[:, 2, 0][None]
        with np.errstate(invalid="ignore"):
            z_top = pts[seeds][:, 2][:, None] + xtop * a_z
            d_lim = (z_top - table_z - self.fingertip_clearance) / -a_z - g.pad_length / 2
        d = np.minimum(self.pad_depths[None, None], d_lim[..., None])  # (S, A, D)
        ok = np.isfinite(xtop)[..., None] & (d >= 0.008)
        with np.errstate(invalid="ignore"):  # inf + -inf where no surface: masked by ok
            tip = np.where(ok, xtop[..., None] + d + g.pad_length / 2, -np.inf)
        D = tip.shape[-1]
        # Footprint: strip points above the fingertip plane, per depth (E1, D).
        F = xs[:, None] <= tip.astype(np.float32).reshape(S * A, D)[seg]
        ymax = np.full((S * A, D), -np.inf)
        ymin = np.full((S * A, D), np.inf)
        n_f = np.zeros((S * A, D), dtype=np.intp)
        if idx.size:
            for j in range(D):
                ymax[filled, j] = np.maximum.reduceat(np.where(F[:, j], ys, -np.inf), starts[filled])
                ymin[filled, j] = np.minimum.reduceat(np.where(F[:, j], ys, np.inf), starts[filled])
                n_f[filled, j] = np.add.reduceat(F[:, j].astype(np.intp), starts[filled])
        ymax, ymin, n_f = ymax.reshape(S, A, D), ymin.reshape(S, A, D), n_f.reshape(S, A, D)
        wc = ymax - ymin
        ok &= (n_f >= 8) & (wc >= 0.005) & (wc <= 0.080)
        ok &= (ymax < HALF_WINDOW - 0.003) & (ymin > -HALF_WINDOW + 0.003)
        si, ai, di = np.nonzero(ok)
        # Nearby seeds give the same grasp: keep one per frame, depth and 4 mm cell.
        Rg = R[ai]
        dpc = d[si, ai, di]
        ymid = 0.5 * (ymax[si, ai, di] + ymin[si, ai, di])
        tcp = (pts[seeds][si] + Rg[:, :, 0] * (xtop[si, ai] + dpc)[:, None]
               + Rg[:, :, 1] * ymid[:, None])
        key = np.column_stack([ai, di, np.floor(tcp / 0.004).astype(np.int64)])
        first = np.sort(np.unique(key, axis=0, return_index=True)[1])
        si, ai, di = si[first], ai[first], di[first]
        Rg, dpc, tcp = Rg[first], dpc[first], tcp[first]
        # Stage 2: antipodality of the survivors, from the points of their own footprints only:
        # one row per footprint point, grouped by candidate (every candidate has >= 8). The
        # -y' finger is tested only where the +y' one passed (about 30 % of the candidates);
        # normals are read only in the contact bands.
        cseg = si * A + ai
        lens = count[cseg]
        r = np.repeat(np.arange(len(si)), lens)
        e = np.repeat(starts[cseg] - (np.cumsum(lens) - lens), lens) + np.arange(int(lens.sum()))
        inside = F[e, di[r]]
        r, e = r[inside], e[inside]
        ye, ze, kk = ys[e], zs[e], idx[e] % K                          # (E,) grasp frame

        def normal_xy(e: NDArray[np.intp]) -> FloatArray:
            """x'/y' parts of the world normals of footprint points ``e`` in their grasp frames."""
            return np.einsum("ej,ejk->ek", nrm[nb[si[r[e]], kk[e]]], R[ai[r[e]]][:, :, :2])

        cmu = np.cos(np.arctan(self.mu))
        everyone = np.arange(len(r))
        cos_p = _side_cos(r, len(si), ye, ze, ymax[si, ai, di], +1.0, everyone, normal_xy)
        cos_m = np.zeros_like(cos_p)
        plus = np.flatnonzero(cos_p >= cmu)
        if plus.size:
            sub = np.flatnonzero(np.isin(r, plus, assume_unique=False))
            rows = np.searchsorted(plus, r[sub])
            cos_m[plus] = _side_cos(rows, plus.size, ye[sub], ze[sub], ymin[si, ai, di][plus], -1.0,
                                    sub, normal_xy)
        width = wc[si, ai, di] + self.width_margin
        keep = (cos_p >= cmu) & (cos_m >= cmu)
        keep &= lowest_fingertip_z(Rg, tcp, width, g) >= table_z + self.fingertip_clearance
        anti = 0.5 + 0.5 * (np.minimum(cos_p, cos_m) - cmu) / (1 - cmu)
        height = 0.9 + 0.1 * np.clip((z_top[si, ai] - table_z) / 0.15, 0, 1)
        margin = 1 - 0.15 * np.clip((width - 0.06) / 0.02, 0, 1)
        quality = anti * self.tilt_cos[ai] * height * margin
        k = keep
        return {"R": Rg[k], "t": (tcp - Rg[:, :, 0] * dpc[:, None])[k], "width": width[k],
                "depth": dpc[k] + g.pad_length / 2, "quality": quality[k]}


_ZBINS = np.array([-0.00825, -0.00275, 0.00275, 0.00825])  # centres of 4 bins across the pad


def _side_cos(rows: NDArray[np.intp], n_cand: int, y: NDArray[np.float32], z: NDArray[np.float32],
              yext: FloatArray, sign: float, elems: NDArray[np.intp],
              normal_xy: Callable[[NDArray[np.intp]], FloatArray]) -> FloatArray:
    """``cos φ · cos ψ`` of one finger's contact (``sign`` +1: the +y' finger), shape (C,).

    The footprint points of C candidates, one per row: ``rows`` (E,) the candidate of each,
    ascending, every candidate present; ``y``, ``z`` their ``y'``, ``z'`` in the grasp frame;
    ``yext`` (C,) the contact's ``y'``; ``normal_xy(elems[m])`` the x'/y' parts of the
    normals of the points ``m``. ``φ``: the silhouette's angle to the finger plane,
    ``atan |dy/dz|`` of a least-squares line through the extreme ``y'`` of four z'-bins
    across the pad. ``ψ``: tilt of the contact surface, ``cos ψ`` = the x'–y' normal's cosine
    to ``±y'`` averaged over the band within 4 mm of the extreme; a normal facing the approach
    origin (``−n·x' ≥ cos 30°``) is a top face at its edge, i.e. a wall below it (``cos ψ =
    1``); a band without normals counts as a wall too.
    """
    y = sign * y
    bins = np.clip(np.floor((z + 0.011) / 0.0055), 0, 3)
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    ext = np.stack([np.maximum.reduceat(np.where(bins == b, y, -np.inf), starts) for b in range(4)], -1)
    w = np.isfinite(ext)                                               # (C, 4)
    n = w.sum(-1)
    zm = np.where(w, _ZBINS, 0).sum(-1) / np.maximum(n, 1)
    em = np.where(w, ext, 0).sum(-1) / np.maximum(n, 1)
    dz = np.where(w, _ZBINS - zm[:, None], 0)
    slope = (dz * np.where(w, ext - em[:, None], 0)).sum(-1) / np.maximum((dz**2).sum(-1), 1e-12)
    cos_phi = np.where(n >= 2, 1 / np.sqrt(1 + slope**2), 0.0)
    band = np.flatnonzero(y >= sign * yext[rows] - 0.004)
    N = normal_xy(elems[band])
    nx, ny = N[:, 0], sign * N[:, 1]
    nn = np.hypot(nx, ny)
    has_n = nn > 1e-6
    c = np.where(-nx >= np.cos(np.pi / 6) * nn, 1.0, ny / np.maximum(nn, 1e-12))
    m = np.bincount(rows[band][has_n], minlength=n_cand)
    total = np.bincount(rows[band][has_n], weights=c[has_n], minlength=n_cand)
    cos_psi = np.where(m > 0, total / np.maximum(m, 1), 1.0)
    return cos_phi * cos_psi
