"""Oracle detector: analytic antipodal grasps on the true object meshes (privileged).

It is the ceiling of the benchmark: a failure with the oracle is a harness (robot, physics,
executor) failure, not a detection failure. For every object, in the world frame:

1. frames: approaches straight down and tilted 15°/30° toward four azimuths, twelve closing
   angles over 180° (:mod:`simbench.geometry.antipodal`), about the centre of the object's box;
2. lines ∥ the closing axis at pad-centre levels every 7.5 mm below the object's top and at
   z' ∈ {−8, 0, 8} mm are cut with the mesh (2-D point-in-triangle tests in the plane ⊥ y).
   Consecutive hits alternate between surfaces facing −y and +y: any pair (−, +) no wider
   than 80 mm is a parallel-jaw grasp of the solid between them (a box across, a cup
   across its walls, a bowl by its rim). Its pad centre must sit 0.5–3 cm below the first
   surface of that segment's own footprint, its fingertips 8 mm above the table;
3. touch contacts: within the pad prism (35 × 22 mm pads, the pre-shaped opening) each
   closing pad first touches the object's extreme sample along ∓y. A touch inside the pad
   has the pad normal as contact normal (flat pad on a face, edge or vertex), one on the pad
   rim the surface normal. Antipodal (Nguyen 1988; Dex-Net 2.0, Mahler et al. 2017) when
   the force line between the two contact patches (1.5 mm deep: the pad compliance) lies
   in both friction cones of μ = 0.5: ``cos ≥ cos(atan μ)``. The grasp is re-centred between
   the touches and must pass again (the opening moved);
4. collision: :func:`simbench.geometry.gripper.collision_free` against surface samples of all
   objects (the target's own outside the closing region included: mug handles, bowl walls)
   and the table, with the 10 cm approach sweep;
5. score ∈ (0, 1]: antipodality · verticality · gravity torque arm about the contact axis ·
   opening margin · pad overlap · clearance (a fatter gripper fits too) · pile order
   (objects nothing rests on first). Objects with no grasp at μ = 0.5 are retried at
   μ = 0.9 (the MJCF pads have μ = 1.2) with the score halved.

Grasps are returned in the camera frame, ``object_id`` = the scene object index, best first.
Deterministic: surface samples use a fixed seed per object slot.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.detectors.oracle.surface import WorldMesh, line_grid_hits, world_mesh
from simbench.geometry.antipodal import (
    approach_directions,
    grasp_rotations,
    to_camera_graspset,
)
from simbench.geometry.gripper import (
    DEFAULT_GEOMETRY,
    GripperGeometry,
    collision_free,
    lowest_fingertip_z,
)

__all__ = ["OracleConfig", "OracleDetector"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OracleConfig:
    """Options of :class:`OracleDetector` (``oracle[key=value;...]``)."""

    mu: float = option(0.5, "friction coefficient of the antipodal test")
    fallback_mu: float = option(0.9, "looser friction tried for an object with no grasp at mu")
    n_angles: int = option(12, "closing angles per approach direction")
    tilts_deg: tuple[float, ...] = option((15.0, 30.0), "tilts of the non-vertical approaches (deg)")
    n_azimuths: int = option(4, "azimuths per tilt")
    level_step: float = option(0.0075, "spacing of the grasp heights tried on a mesh (m)")
    line_offsets: tuple[float, ...] = option((-0.008, 0.0, 0.008), "closing-line offsets across the pads (m)")
    sample_spacing: float = option(0.0035, "surface sample spacing on the true meshes (m)")
    max_per_object: int = option(50, "most grasps returned per object")
    geometry: GripperGeometry = option(DEFAULT_GEOMETRY, "finger and palm geometry of the 2F-85")


@register("oracle")
class OracleDetector(Detector):
    """Privileged oracle: analytic antipodal grasps on the true meshes, collision-checked."""

    needs_privileged = True

    Config = OracleConfig

    def __init__(self, config: OracleConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(OracleConfig, config, options, "oracle")
        mu, fallback_mu, n_angles, tilts_deg = cfg.mu, cfg.fallback_mu, cfg.n_angles, cfg.tilts_deg
        n_azimuths, level_step, line_offsets = cfg.n_azimuths, cfg.level_step, cfg.line_offsets
        sample_spacing, max_per_object, geometry = cfg.sample_spacing, cfg.max_per_object, cfg.geometry
        self.mu = mu
        self.fallback_mu = fallback_mu
        self.rotations = grasp_rotations(approach_directions(tilts_deg, n_azimuths), n_angles)
        self.level_step = level_step
        self.line_offsets = np.asarray(line_offsets, dtype=np.float64)
        self.spacing = sample_spacing
        self.max_per_object = max_per_object
        self.geometry = geometry
        self.width_margin = 0.002
        self.max_contact_width = 0.080
        self.min_contact_width = 0.005
        self.pad_depth_range = (0.005, 0.030)   # pad centre below the first surface
        self.fingertip_clearance = 0.008
        self.touch_depth = 0.0015      # pad rubber compliance: contact patch depth
        self.max_checked = 1024        # candidates checked per object and μ (4 chunks)

    def detect(self, obs: Observation) -> GraspSet:
        priv = obs.privileged
        if priv is None:
            raise ValueError("the oracle needs privileged ground truth (needs_privileged=True)")
        n = len(priv.object_ids)
        meshes = [world_mesh(priv.object_meshes[i], np.asarray(priv.object_poses[i]),
                             self.spacing, np.random.default_rng(1000 + i)) for i in range(n)]
        if not meshes:
            return GraspSet.empty()
        scene = np.concatenate([m.samples for m in meshes])
        owner = np.concatenate([np.full(len(m.samples), i) for i, m in enumerate(meshes)])
        pile = _pile_scores(meshes, scene, owner, priv.table_height)
        tree = cKDTree(scene)
        parts = []
        for i, m in enumerate(meshes):
            got = self._object_grasps(m, scene, tree, priv.table_height)
            got["score"] = got["score"] * pile[i]
            got["id"] = np.full(len(got["width"]), int(priv.object_ids[i]))
            parts.append(got)
        C = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        if len(C["width"]) == 0:
            return GraspSet.empty()
        order = np.argsort(-C["score"], kind="stable")
        C = {k: v[order] for k, v in C.items()}
        return to_camera_graspset(obs.world_T_cam, C["R"], C["t"], C["score"], C["width"],
                                  C["depth"], C["id"], self.geometry.pad_width)

    # ------------------------------------------------------------------ per object
    def _object_grasps(self, m: WorldMesh, scene: FloatArray, tree: cKDTree, table_z: float,
                       ) -> dict[str, FloatArray]:
        """Best collision-free grasps on one object, at μ, else at the fallback μ (score ×½)."""
        with np.errstate(invalid="ignore", divide="ignore"):  # inf/NaN mark misses (masked)
            c = self._candidates(m, table_z)
        got = self._check(m, c, scene, tree, table_z, self.mu)
        if len(got["width"]) == 0:
            got = self._check(m, c, scene, tree, table_z, self.fallback_mu)
            got["score"] = got["score"] * 0.5
        return got

    def _check(self, m: WorldMesh, c: dict[str, FloatArray], scene: FloatArray, tree: cKDTree,
               table_z: float, mu: float) -> dict[str, FloatArray]:
        """Touch antipodality and collisions, most promising candidates first, 256 at a time.

        Stops once ``max_per_object`` grasps passed (or ``max_checked`` were tried) and
        returns the best ``max_per_object`` of those.
        """
        g = self.geometry
        fat = replace(g, finger_thickness=g.finger_thickness + 0.01,
                      finger_width=g.finger_width + 0.02, palm_thickness=g.palm_thickness + 0.02)
        out: dict[str, list[FloatArray]] = {k: [] for k in ("R", "t", "width", "depth", "score")}
        total, n = 0, min(len(c["width"]), self.max_checked)
        for s in range(0, n, 256):
            k = np.arange(s, min(s + 256, n))
            ok, ymid, width, cos_min = self._touch(m, c, k, c["ymid"][k], c["width"][k], mu)
            k, ymid, width, cos_min = k[ok], ymid[ok], width[ok], cos_min[ok]
            ok, _, width2, cos2 = self._touch(m, c, k, ymid, width, mu)   # again, centred
            ok &= np.abs(width2 - width) < 0.001
            k, ymid, width, cos_min = k[ok], ymid[ok], width[ok], np.minimum(cos_min, cos2)[ok]
            R, dpc = c["R"][k], c["depth_pc"][k]
            tcp = c["origin"] + np.einsum("nij,nj->ni", R, np.stack(
                [c["x"][k], ymid, c["z"][k]], 1))
            ok = lowest_fingertip_z(R, tcp, width, g) >= table_z + self.fingertip_clearance
            poses = np.tile(np.eye(4), (len(k), 1, 1))
            poses[:, :3, :3], poses[:, :3, 3] = R, tcp - R[:, :, 0] * dpc[:, None]
            depth = dpc + g.pad_length / 2
            ok[ok] = collision_free(scene, poses[ok], width[ok], depth[ok], table_z, geometry=g,
                                    tree=tree)
            if not ok.any():
                continue
            poses, R, dpc, tcp, width, depth, cos_min = (
                v[ok] for v in (poses, R, dpc, tcp, width, depth, cos_min))
            roomy = collision_free(scene, poses, width, depth, table_z + 0.005, geometry=fat,
                                   tree=tree)
            score = (_grasp_quality(R, tcp, width, dpc, cos_min, np.cos(np.arctan(mu)), m.com)
                     * np.where(roomy, 1.0, 0.85))
            for key, v in (("R", R), ("t", poses[:, :3, 3]), ("width", width), ("depth", depth),
                           ("score", score)):
                out[key].append(v)
            total += len(width)
            if total >= self.max_per_object:
                break
        if total == 0:
            return {"R": np.zeros((0, 3, 3)), "t": np.zeros((0, 3)), "width": np.zeros(0),
                    "depth": np.zeros(0), "score": np.zeros(0)}
        res = {k: np.concatenate(v) for k, v in out.items()}
        best = np.argsort(-res["score"], kind="stable")[: self.max_per_object]
        return {k: v[best] for k, v in res.items()}

    def _candidates(self, m: WorldMesh, table_z: float) -> dict[str, FloatArray]:
        """Line-contact candidates on one object (step 2), most promising first.

        Returns per candidate its frame ``R`` and frame index ``g``, line ``(x, z)`` and
        line id, the segment's centre ``ymid`` and width (frame coordinates about
        ``origin``), and the pad-centre depth below the segment's first surface; plus the
        object's samples in every frame, ``S`` (G, S, 3) float32.
        """
        g = self.geometry
        R = self.rotations                                            # (G, 3, 3)
        origin = 0.5 * (m.vertices.min(0) + m.vertices.max(0))
        S = np.matmul(m.samples - origin, R)                          # (G, S, 3) frame coords
        offs = self.line_offsets
        reach = np.abs(offs).max() + g.finger_width / 2
        x0 = np.where(np.abs(S[..., 2]) <= reach, S[..., 0], np.inf).min(1)  # (G,) object top
        x0 = np.where(np.isfinite(x0), x0, 0.0)
        lo, hi = self.pad_depth_range
        levels = np.arange(lo, lo + 0.075 + 1e-9, self.level_step)     # below the top
        ys, ns = line_grid_hits(m, R, origin, x0, levels, offs)       # (G, L, H)
        H = ys.shape[-1]
        iu, ju = np.triu_indices(H, 1)
        yi, yj = ys[..., iu], ys[..., ju]                             # (G, L, P)
        cos_line = np.minimum(-ns[..., iu], ns[..., ju])
        wc = yj - yi
        valid = ((cos_line > 0) & (wc >= self.min_contact_width)
                 & (wc <= self.max_contact_width))                    # NaN compares False
        gi, li, pi = np.nonzero(valid)
        yi, yj, wc, cos_line = (v[gi, li, pi] for v in (yi, yj, wc, cos_line))
        x_line = x0[gi] + levels[li // len(offs)]
        oi = li % len(offs)
        # First surface of the segment's footprint, from a height profile per (frame, offset).
        prof, edges = _height_profiles(S, offs, g.finger_width / 2)   # (G, nO, B)
        nb = prof.shape[-1]
        b0 = np.clip(np.searchsorted(edges, yi - 0.01) - 1, 0, nb - 1)
        b1 = np.clip(np.searchsorted(edges, yj + 0.01) - 1, 0, nb - 1)
        inside = (np.arange(nb) >= b0[:, None]) & (np.arange(nb) <= b1[:, None])
        d = x_line - np.where(inside, prof[gi, oi], np.inf).min(1)
        ok = (d >= lo - 1e-9) & (d <= hi + 1e-9)
        Rg = R[gi]
        ymid = 0.5 * (yi + yj)
        tcp = origin + np.einsum("nij,nj->ni", Rg, np.stack([x_line, ymid, offs[oi]], 1))
        ok &= lowest_fingertip_z(Rg, tcp, wc, g) >= table_z + self.fingertip_clearance
        # Lines through a shared edge or vertex report the same pair twice.
        key = np.column_stack([gi, li, np.rint(yi * 1e4), np.rint(yj * 1e4)])[ok]
        keep = np.flatnonzero(ok)[np.unique(key, axis=0, return_index=True)[1]]
        # Check order: the final score's factors with the line contacts' antipodality.
        pre = _grasp_quality(Rg[keep], tcp[keep], wc[keep], d[keep], cos_line[keep], 0.0, m.com)
        keep = keep[np.argsort(-pre, kind="stable")]
        return {"R": Rg[keep], "g": gi[keep], "line": gi[keep] * ys.shape[1] + li[keep],
                "x": x_line[keep], "z": offs[oi[keep]], "ymid": ymid[keep],
                "width": wc[keep] + self.width_margin, "depth_pc": d[keep], "origin": origin,
                "S": S.astype(np.float32)}

    def _touch(self, m: WorldMesh, c: dict[str, FloatArray], k: NDArray[np.intp],
               ymid: FloatArray, width: FloatArray,
               mu: float) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, FloatArray]:
        """Touch contacts of candidates ``k`` centred at ``ymid`` (step 3).

        The prism of a candidate is its line's band of samples (``|x' − x| ≤ pad_length/2``,
        ``|z' − z| ≤ pad_width/2``) within the pre-shaped opening about ``ymid``; the +
        finger touches the sample of largest ``y'`` (P), the − finger that of smallest (Q).
        The force line joins the contact patches (samples within ``touch_depth`` of P, Q) at
        their least (x', z') offset ``d``; cosines ``d̂·c_P`` and ``−d̂·c_Q`` with the
        contact normals ``c``. Returns (ok, centre between P and Q, width ``P_y − Q_y`` +
        margin, min cosine).
        """
        g = self.geometry
        if len(k) == 0:
            return np.zeros(0, bool), ymid, width, np.zeros(0)
        S, gk = c["S"], c["g"][k]
        lines, inv = np.unique(c["line"][k], return_inverse=True)
        first = np.searchsorted(c["line"][k][np.argsort(inv, kind="stable")], lines)
        rep = np.argsort(inv, kind="stable")[first]                  # one candidate per line
        Sx, Sz = S[gk[rep], :, 0], S[gk[rep], :, 2]                   # (U, S)
        band = ((np.abs(Sx - c["x"][k][rep, None]) <= g.pad_length / 2)
                & (np.abs(Sz - c["z"][k][rep, None]) <= g.pad_width / 2))
        rows, cols = np.nonzero(band)
        cnt = np.bincount(rows, minlength=len(lines))
        kb = max(int(cnt.max()), 1)
        rank = np.arange(len(rows)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        idx = np.zeros((len(lines), kb), dtype=np.intp)
        real = np.zeros((len(lines), kb), dtype=bool)
        idx[rows, rank], real[rows, rank] = cols, True
        near, real = idx[inv], real[inv]                              # (n, Kb)
        centre = np.stack([c["x"][k], ymid, c["z"][k]], 1).astype(np.float32)
        loc = (S[gk[:, None], near] - centre[:, None]).astype(np.float64)   # (n, Kb, 3)
        x, y, z = loc[..., 0], loc[..., 1], loc[..., 2]
        prism = real & (np.abs(y) <= g.opening(width)[:, None] / 2)
        rows = np.arange(len(k))
        pk = np.where(prism, y, -np.inf).argmax(1)
        qk = np.where(prism, y, np.inf).argmin(1)
        P, Q = loc[rows, pk], loc[rows, qk]
        R = c["R"][k]
        tol = 0.003

        def normal(X: FloatArray, col: NDArray[np.intp], sign: float) -> FloatArray:
            rim = ((np.abs(X[:, 0]) > g.pad_length / 2 - tol)
                   | (np.abs(X[:, 2]) > g.pad_width / 2 - tol))
            surface = np.einsum("ni,nij->nj", m.sample_normals[near[rows, col]], R)
            return np.where(rim[:, None], surface, np.array([0.0, sign, 0.0]))

        def box(patch: NDArray[np.bool_], v: FloatArray) -> tuple[FloatArray, FloatArray]:
            return np.where(patch, v, np.inf).min(1), np.where(patch, v, -np.inf).max(1)

        def gap(a: tuple[FloatArray, FloatArray], b: tuple[FloatArray, FloatArray]) -> FloatArray:
            """Signed least offset from interval b to interval a (0 when they overlap)."""
            return np.where(a[0] > b[1], a[0] - b[1], np.where(a[1] < b[0], a[1] - b[0], 0.0))

        patch_p = prism & (y >= P[:, 1:2] - self.touch_depth)
        patch_q = prism & (y <= Q[:, 1:2] + self.touch_depth)
        dvec = np.stack([gap(box(patch_p, x), box(patch_q, x)), P[:, 1] - Q[:, 1],
                         gap(box(patch_p, z), box(patch_q, z))], 1)
        dhat = dvec / np.maximum(np.linalg.norm(dvec, axis=1), 1e-12)[:, None]
        cos_min = np.minimum(np.einsum("ni,ni->n", dhat, normal(P, pk, 1.0)),
                             -np.einsum("ni,ni->n", dhat, normal(Q, qk, -1.0)))
        wc = P[:, 1] - Q[:, 1]
        ok = (prism.any(1) & (cos_min >= np.cos(np.arctan(mu)))
              & (wc >= self.min_contact_width) & (wc <= self.max_contact_width))
        return ok, ymid + 0.5 * (P[:, 1] + Q[:, 1]), wc + self.width_margin, cos_min


def _height_profiles(S: FloatArray, offsets: FloatArray, half_width: float,
                     bin_size: float = 0.002) -> tuple[FloatArray, FloatArray]:
    """First-surface profile ``min x'`` per y' bin of the samples within ``half_width`` of
    each z' offset: ``(G, n_offsets, B)`` (``inf`` where empty) and the bin edges ``(B+1,)``."""
    ymax = float(np.abs(S[..., 1]).max()) + 0.02
    edges = np.arange(-ymax, ymax + bin_size, bin_size)
    nb = len(edges) - 1
    b = np.clip(np.floor((S[..., 1] + ymax) / bin_size).astype(np.int64), 0, nb - 1)  # (G, S)
    G = S.shape[0]
    out = np.full((G, len(offsets), nb), np.inf)
    gidx = np.broadcast_to(np.arange(G)[:, None], b.shape)
    for k, off in enumerate(offsets):
        sel = np.abs(S[..., 2] - off) <= half_width
        flat = np.full(G * nb, np.inf)
        np.minimum.at(flat, gidx[sel] * nb + b[sel], S[..., 0][sel])
        out[:, k] = flat.reshape(G, nb)
    return out, edges


def _grasp_quality(R: FloatArray, tcp: FloatArray, width: FloatArray, depth_pc: FloatArray,
                   cos_min: FloatArray, cmu: float, com: FloatArray) -> FloatArray:
    """Per-grasp score factors in (0, 1], multiplied (``depth_pc``: pad centre below the top).

    - antipodality ``0.5 + 0.5 (cos_min − cos(atan μ)) / (1 − cos(atan μ))``;
    - verticality ``cos(tilt)`` (top-down grasps are the easiest to execute);
    - torque arm: the gravity torque about the contact axis is ``m g · r``, ``r`` the
      horizontal part of the COM offset ⊥ the closing axis; factor ``1 / (1 + (r / 3 cm)²)``;
    - opening margin ``1 − 0.15 · clip((w − 6 cm) / 2 cm, 0, 1)``;
    - pad overlap ``0.75 + 0.25 · clip((d − 0.5 cm) / 2.5 cm, 0, 1)`` (deeper holds more).
    """
    anti = 0.5 + 0.5 * (cos_min - cmu) / (1 - cmu)
    vert = np.clip(-R[:, 2, 0], 1e-3, 1.0)
    y = R[:, :, 1]
    v = com - tcp
    v -= np.einsum("ni,ni->n", v, y)[:, None] * y
    arm = np.linalg.norm(v[:, :2], axis=1)
    torque = 1.0 / (1.0 + (arm / 0.03) ** 2)
    margin = 1 - 0.15 * np.clip((width - 0.06) / 0.02, 0, 1)
    overlap = 0.75 + 0.25 * np.clip((depth_pc - 0.005) / 0.025, 0, 1)
    return anti * vert * torque * margin * overlap


def _pile_scores(meshes: list[WorldMesh], scene: FloatArray, owner: NDArray[np.intp],
                 table_z: float, cell: float = 0.005) -> FloatArray:
    """Per-object pile-order factor: objects on top of the pile first.

    From a top-down height map of all surface samples (``cell`` metres): ``covered`` is the
    fraction of an object's cells whose highest sample belongs to another object (something
    rests on or overhangs it). Factor ``(1 if resting on others else 0.9) · (1 − 0.5 min(1,
    5 covered))``; "resting on others" = its lowest point 1 cm or more above the table.
    """
    key = np.floor(scene[:, :2] / cell).astype(np.int64)
    cid = np.unique(key, axis=0, return_inverse=True)[1].ravel()
    order = np.lexsort((scene[:, 2], cid))
    last = np.r_[cid[order][1:] != cid[order][:-1], True]
    top_owner = np.empty(cid.max() + 1, dtype=np.int64)
    top_owner[cid[order][last]] = owner[order][last]
    out = np.empty(len(meshes))
    for i, m in enumerate(meshes):
        cells = np.unique(cid[owner == i])
        covered = float(np.mean(top_owner[cells] != i)) if cells.size else 0.0
        on_others = m.vertices[:, 2].min() >= table_z + 0.01
        out[i] = (1.0 if on_others else 0.9) * (1 - 0.5 * min(1.0, 5 * covered))
    return out
