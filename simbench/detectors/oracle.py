"""Oracle detector: analytic antipodal grasps on the true object meshes (privileged).

It is the ceiling of the benchmark: a failure with the oracle is a harness (robot, physics,
executor) failure, not a detection failure. For every object, in the world frame:

1. grasp frames: approaches straight down and tilted 15°/30° toward four azimuths, twelve
   closing angles over 180° (:mod:`antipodal_sampling`); the approach line passes through
   the centre of the object's extent along the closing axis (or, for objects wider than the
   stroke, near each end, which finds rim/wall grasps on bowls);
2. first surface: the smallest approach coordinate of the object's surface samples inside
   the finger footprint; pad-centre levels 1.5 / 2.25 / 3 cm below it (and the deepest
   level that keeps the fingertips 8 mm above the table, if shallower);
3. contacts: the line through the pad centre along ``±y`` is intersected with the mesh
   (vectorised 2-D point-in-triangle tests in the plane ⊥ y); each finger's contact is the
   first hit coming from its side of the ±42.5 mm window. A hit on a back face means the
   finger would start inside material: rejected;
4. antipodal test (Nguyen 1988; Dex-Net 2.0, Mahler et al. 2017): both outward face
   normals within the friction cone of μ = 0.5 about the closing axis,
   ``n·(±y) ≥ cos(atan μ)``; the contact distance must be in [5, 80] mm (clearance to the
   85 mm stroke); the object's surface inside the pad prism must not stick out past the
   centre-line contacts (else the real first contact is off-centre);
5. collision: :func:`simbench.gripper_model.collision_free` against surface samples of all
   objects (the target's own samples outside the closing region included: mug handles,
   bowl walls) and the table, with the 10 cm approach sweep;
6. score ∈ (0, 1]: product of antipodality, approach verticality, gravity torque arm about
   the contact axis, pile order (objects nothing rests on, resting-on-others first),
   clearance (a fatter gripper also fits), opening margin and pad overlap.

Grasps are returned in the camera frame; ``object_id`` is the scene object index.
Deterministic: surface samples use a fixed seed per object slot.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.detectors.antipodal_sampling import (
    approach_directions,
    grasp_rotations,
    to_camera_graspset,
)
from simbench.detectors.base import Detector, Mesh, Observation
from simbench.detectors.registry import register
from simbench.grasps import GraspSet
from simbench.gripper_model import (
    DEFAULT_GEOMETRY,
    GripperGeometry,
    collision_free,
    lowest_fingertip_z,
)

__all__ = ["OracleDetector", "WorldMesh", "line_mesh_hits", "sample_surface"]

FloatArray = NDArray[np.float64]
HALF_WINDOW = 0.0425  # rays start at ±max_opening/2 from the window centre


@dataclass(frozen=True)
class WorldMesh:
    """A mesh in world coordinates with outward unit face normals and surface samples."""

    vertices: FloatArray        # (V, 3)
    faces: NDArray[np.int64]    # (F, 3), counter-clockwise seen from outside
    normals: FloatArray         # (F, 3)
    samples: FloatArray         # (S, 3)
    sample_normals: FloatArray  # (S, 3)
    com: FloatArray             # (3,) volume centroid (uniform density)


def _signed_volume_terms(v: FloatArray, f: NDArray[np.int64]) -> tuple[FloatArray, FloatArray]:
    """Per-face signed tetra volumes ``det(a, b, c)/6`` and tetra centroids ``(a+b+c)/4``."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0, (a + b + c) / 4.0


def sample_surface(v: FloatArray, f: NDArray[np.int64], n: int,
                   rng: np.random.Generator) -> tuple[FloatArray, NDArray[np.intp]]:
    """``n`` area-weighted uniform surface samples and their face indices.

    A point on triangle (a, b, c) is ``a + r1 (b − a) + r2 (c − a)`` with ``(r1, r2)``
    uniform on the unit square folded onto the triangle (``r1 + r2 > 1 → 1 − r``).
    """
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    face = rng.choice(len(f), size=n, p=area / area.sum())
    r = rng.random((n, 2))
    fold = r.sum(axis=1) > 1
    r[fold] = 1 - r[fold]
    pts = a[face] + r[:, :1] * (b - a)[face] + r[:, 1:] * (c - a)[face]
    return pts, face


def world_mesh(mesh: Mesh, pose: FloatArray, spacing: float, rng: np.random.Generator) -> WorldMesh:
    """Move ``mesh`` by ``pose``, orient faces outward, sample the surface every ~``spacing``."""
    v = np.asarray(mesh[0], dtype=np.float64) @ pose[:3, :3].T + pose[:3, 3]
    f = np.asarray(mesh[1], dtype=np.int64).reshape(-1, 3)
    vol, cen = _signed_volume_terms(v, f)
    if vol.sum() < 0:  # inward winding: flip so that normals point out of the solid
        f, vol = f[:, ::-1].copy(), -vol
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    area2 = np.linalg.norm(n, axis=1)
    ok = area2 > 1e-14
    f, n, area2, vol, cen = f[ok], n[ok], area2[ok], vol[ok], cen[ok]
    n /= area2[:, None]
    count = int(np.clip(0.5 * area2.sum() / spacing**2, 300, 6000))
    pts, face = sample_surface(v, f, count, rng)
    com = (vol[:, None] * cen).sum(0) / vol.sum() if abs(vol.sum()) > 1e-12 else v.mean(0)
    return WorldMesh(v, f, n, pts, n[face], com)


def line_mesh_hits(m: WorldMesh, R: FloatArray, origin: FloatArray, lines: FloatArray,
                   ) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.intp]]:
    """Intersections of lines parallel to each frame's ``y`` with the mesh.

    ``R`` (G, 3, 3) frames, ``origin`` (3,), ``lines`` (G, L, 2) line positions ``(x', z')``
    in frame coordinates ``p' = Rᵀ (p − origin)``. In the plane ⊥ y a line is a point ``p``
    and a face a 2-D triangle ``(a, b, c)``; it is hit when the edge functions
    ``w_a = (c − b) × (p − b)``, ``w_b = (a − c) × (p − c)``, ``w_c = (b − a) × (p − a)``
    share a sign (edges count as inside), at
    ``y' = (w_a y_a + w_b y_b + w_c y_c) / (w_a + w_b + w_c)``.
    Only faces whose z' range meets the lines' z' range are tested (K ≪ F per frame).
    Returns ``y'`` (G, L, K) (NaN where missed), the hit mask and the face ids (G, K).
    """
    loc = np.matmul(m.vertices - origin, R)                        # (G, V, 3)
    fz = loc[:, :, 2][:, m.faces]                                   # (G, F, 3)
    zlo, zhi = lines[..., 1].min(1)[:, None], lines[..., 1].max(1)[:, None]
    near = (fz.min(-1) <= zhi + 1e-9) & (fz.max(-1) >= zlo - 1e-9)  # (G, F)
    k = max(int(near.sum(1).max()), 1)
    fid = np.argsort(~near, axis=1, kind="stable")[:, :k]           # crossing faces first
    live = np.take_along_axis(near, fid, 1)                         # (G, K)
    tri = loc[np.arange(len(R))[:, None, None], m.faces[fid]]      # (G, K, 3 verts, 3)
    ax, az = tri[:, None, :, :, 0], tri[:, None, :, :, 2]           # (G, 1, K, 3)
    px, pz = lines[..., 0][..., None], lines[..., 1][..., None]     # (G, L, 1)

    def edge(i: int, j: int) -> FloatArray:  # (q_j − q_i) × (p − q_i), (G, L, K)
        return ((ax[..., j] - ax[..., i]) * (pz - az[..., i])
                - (az[..., j] - az[..., i]) * (px - ax[..., i]))

    wa, wb, wc = edge(1, 2), edge(2, 0), edge(0, 1)
    tot = wa + wb + wc
    eps = 1e-12
    hit = (((wa >= -eps) & (wb >= -eps) & (wc >= -eps)) | ((wa <= eps) & (wb <= eps) & (wc <= eps)))
    hit &= (np.abs(tot) > 1e-10) & live[:, None]   # drop faces seen edge-on and padding
    ay = tri[:, None, :, :, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        y = (wa * ay[..., 0] + wb * ay[..., 1] + wc * ay[..., 2]) / tot
    return np.where(hit, y, np.nan), hit, fid


def _pick(arr: FloatArray, idx: NDArray[np.intp]) -> FloatArray:
    """``arr[..., idx[...]]`` along the last axis (``arr`` broadcast to ``idx``'s shape + (K,))."""
    return np.take_along_axis(arr, idx[..., None], -1)[..., 0]


@register("oracle")
class OracleDetector(Detector):
    """Privileged oracle: analytic antipodal grasps on the true meshes, collision-checked."""

    needs_privileged = True

    def __init__(self, mu: float = 0.5, n_angles: int = 12,
                 tilts_deg: tuple[float, ...] = (15.0, 30.0), n_azimuths: int = 4,
                 pad_depths: tuple[float, ...] = (0.015, 0.0225, 0.03),
                 sample_spacing: float = 0.0035, max_per_object: int = 50,
                 geometry: GripperGeometry = DEFAULT_GEOMETRY) -> None:
        self.mu = mu
        self.rotations = grasp_rotations(approach_directions(tilts_deg, n_azimuths), n_angles)
        self.pad_depths = tuple(pad_depths)
        self.spacing = sample_spacing
        self.max_per_object = max_per_object
        self.geometry = geometry
        self.width_margin = 0.002
        self.max_contact_width = 0.080
        self.min_contact_width = 0.005
        self.fingertip_clearance = 0.008

    def detect(self, obs: Observation) -> GraspSet:
        priv = obs.privileged
        if priv is None:
            raise ValueError("the oracle needs privileged ground truth (needs_privileged=True)")
        meshes = [world_mesh(priv.object_meshes[i], np.asarray(priv.object_poses[i]), self.spacing,
                             np.random.default_rng(1000 + i)) for i in range(len(priv.object_ids))]
        if not meshes:
            return GraspSet.empty()
        scene = np.concatenate([m.samples for m in meshes])
        owner = np.concatenate([np.full(len(m.samples), i) for i, m in enumerate(meshes)])
        pile = _pile_scores(meshes, scene, owner, priv.table_height)
        # inf / NaN mark frames without a footprint or a hit; they are masked out, not errors.
        with np.errstate(invalid="ignore", divide="ignore"):
            cands = [self._candidates(m, priv.table_height) for m in meshes]
        obj = np.concatenate([np.full(len(c["width"]), i) for i, c in enumerate(cands)])
        if obj.size == 0:
            return GraspSet.empty()
        C = {k: np.concatenate([c[k] for c in cands]) for k in cands[0]}
        poses = np.tile(np.eye(4), (len(obj), 1, 1))
        poses[:, :3, :3], poses[:, :3, 3] = C["R"], C["t"]
        tree = cKDTree(scene)
        free = collision_free(scene, poses, C["width"], C["depth"], priv.table_height,
                              geometry=self.geometry, tree=tree)
        keep = np.flatnonzero(free)
        if keep.size == 0:
            return GraspSet.empty()
        fat = replace(self.geometry, finger_thickness=self.geometry.finger_thickness + 0.01,
                      finger_width=self.geometry.finger_width + 0.02,
                      palm_thickness=self.geometry.palm_thickness + 0.02)
        roomy = collision_free(scene, poses[keep], C["width"][keep], C["depth"][keep],
                               priv.table_height + 0.005, geometry=fat, tree=tree)
        score = C["quality"][keep] * pile[obj[keep]] * np.where(roomy, 1.0, 0.85)
        sel = _top_per_object(obj[keep], score, self.max_per_object)
        k = keep[sel]
        ids = np.asarray(priv.object_ids)[obj[k]]
        return to_camera_graspset(obs.world_T_cam, C["R"][k], C["t"][k], score[sel],
                                  C["width"][k], C["depth"][k], ids, self.geometry.pad_width)

    # ------------------------------------------------------------------ per object
    def _candidates(self, m: WorldMesh, table_z: float) -> dict[str, FloatArray]:
        """Antipodal, in-stroke, table-safe candidates on one object (before collisions)."""
        g = self.geometry
        R = self.rotations                                            # (G, 3, 3)
        origin = 0.5 * (m.vertices.min(0) + m.vertices.max(0))
        S = np.matmul(m.samples - origin, R)                           # samples, frame coords
        strip = np.abs(S[..., 2]) <= g.finger_width / 2               # finger footprint in z
        ylo = np.where(strip, S[..., 1], np.inf).min(1)
        yhi = np.where(strip, S[..., 1], -np.inf).max(1)
        ext = yhi - ylo
        # Window centres along y: the middle of the extent, or near both ends when wide.
        wide = ext > self.max_contact_width
        yc = np.stack([np.where(wide, yhi - 0.035, 0.5 * (ylo + yhi)),
                       np.where(wide, ylo + 0.035, np.nan)], 1)       # (G, 2)
        foot = strip[:, None] & (np.abs(S[:, None, :, 1] - yc[..., None]) <= HALF_WINDOW)
        xtop = np.where(foot, S[:, None, :, 0], np.inf).min(-1)       # (G, 2) first surface
        # Pad-centre levels below the first surface, plus the deepest table-safe level.
        a_z = R[:, 2, 0][:, None]                                     # approach · world z (< 0)
        z_top = origin[2] + xtop * a_z + np.nan_to_num(yc) * R[:, 2, 1][:, None]
        d_lim = (z_top - table_z - self.fingertip_clearance) / -a_z - g.pad_length / 2
        levels = np.array(self.pad_depths)
        d = np.concatenate([np.broadcast_to(levels, xtop.shape + levels.shape),
                            np.minimum(d_lim, levels.max())[..., None]], -1)   # (G, 2, D+1)
        ok = np.isfinite(xtop)[..., None] & (d <= d_lim[..., None] + 1e-9) & (d >= 0.005)
        ok[..., -1] &= d_lim < levels.max() - 1e-6                    # extra level: if shallower
        xpc = xtop[..., None] + d                                     # pad-centre x' (G, 2, D+1)
        nG, nW, nD = d.shape
        ok_lines = ok.reshape(nG, -1)
        lines = np.stack([np.where(ok_lines, xpc.reshape(nG, -1), 0.0),
                          np.zeros((nG, nW * nD))], -1)                # (G, L, 2): (x', z')
        yhit, hit, fid = line_mesh_hits(m, R, origin, lines)          # (G, L, K)
        ycw = np.repeat(np.nan_to_num(yc), nD, axis=1)[..., None]     # (G, L, 1)
        ny = np.einsum("gki,gi->gk", m.normals[fid], R[:, :, 1])[:, None]   # n·y (G, 1, K)
        ny = np.broadcast_to(ny, yhit.shape)
        up_ok = hit & (yhit <= ycw + HALF_WINDOW)
        lo_ok = hit & (yhit >= ycw - HALF_WINDOW)
        fp = np.where(up_ok, yhit, -np.inf).argmax(-1)                # first hit from +y
        fm = np.where(lo_ok, yhit, np.inf).argmin(-1)                 # first hit from −y
        yp, ym = _pick(yhit, fp), _pick(yhit, fm)
        cos_p, cos_m = _pick(ny, fp), -_pick(ny, fm)
        valid = ok_lines & up_ok.any(-1) & lo_ok.any(-1)
        cmu = np.cos(np.arctan(self.mu))
        wc = yp - ym
        valid &= (cos_p >= cmu) & (cos_m >= cmu)  # also rejects back faces (finger inside)
        valid &= (wc >= self.min_contact_width) & (wc <= self.max_contact_width)
        gi, li = np.nonzero(valid)
        Rg = R[gi]
        ymid = 0.5 * (yp + ym)[gi, li]
        x_pc = xpc.reshape(nG, -1)[gi, li]
        depth_pc = d.reshape(nG, -1)[gi, li]
        tcp = origin + Rg[:, :, 0] * x_pc[:, None] + Rg[:, :, 1] * ymid[:, None]
        width = wc[gi, li] + self.width_margin
        keep = self._centred(m, Rg, tcp, wc[gi, li]) & (
            lowest_fingertip_z(Rg, tcp, width, g) >= table_z + self.fingertip_clearance)
        gi, li, Rg, tcp = gi[keep], li[keep], Rg[keep], tcp[keep]
        width, depth_pc = width[keep], depth_pc[keep]
        cos_min = np.minimum(cos_p, cos_m)[gi, li]
        quality = _grasp_quality(Rg, tcp, width, depth_pc, cos_min, cmu, m.com)
        return {"R": Rg, "t": tcp - Rg[:, :, 0] * depth_pc[:, None], "width": width,
                "depth": depth_pc + g.pad_length / 2, "quality": quality}

    def _centred(self, m: WorldMesh, R: FloatArray, tcp: FloatArray,
                 wc: FloatArray) -> NDArray[np.bool_]:
        """False where the surface inside the pad prism sticks out past the line contacts.

        The prism is the pads' closing sweep: ``|x'| ≤ pad_length/2``, ``|z'| ≤ pad_width/2``
        around the pad centre, inside the pre-shaped opening. A sample beyond a contact by
        more than 2 mm + the sample spacing would be touched first, off the centre line.
        """
        g = self.geometry
        out = np.ones(len(tcp), dtype=bool)
        tol = 0.002 + self.spacing
        for s in range(0, len(tcp), 256):  # chunks bound memory to (256, S, 3)
            sl = slice(s, s + 256)
            loc = np.matmul(m.samples[None] - tcp[sl, None], R[sl])     # (n, S, 3) frame coords
            open_half = g.opening(wc[sl] + self.width_margin)[:, None] / 2
            prism = ((np.abs(loc[..., 0]) <= g.pad_length / 2)
                     & (np.abs(loc[..., 2]) <= g.pad_width / 2)
                     & (np.abs(loc[..., 1]) <= open_half))
            reach = np.where(prism, np.abs(loc[..., 1]), 0.0).max(1)
            out[sl] = reach <= wc[sl] / 2 + tol
        return out


def _grasp_quality(R: FloatArray, tcp: FloatArray, width: FloatArray, depth_pc: FloatArray,
                   cos_min: FloatArray, cmu: float, com: FloatArray) -> FloatArray:
    """Per-grasp score factors in (0, 1], multiplied.

    - antipodality ``0.5 + 0.5 (cos_min − cos(atan μ)) / (1 − cos(atan μ))``;
    - verticality ``cos(tilt)`` (top-down grasps are the easiest to execute);
    - torque arm: the gravity torque about the contact axis is ``m g · r``, ``r`` the
      horizontal part of the COM offset ⊥ the closing axis; factor ``1 / (1 + (r / 3 cm)²)``;
    - opening margin ``1 − 0.15 · clip((w − 6 cm) / 2 cm, 0, 1)``;
    - pad overlap ``0.9 + 0.1 · clip((d − 1.5 cm) / 1.5 cm, 0, 1)`` (deeper holds more).
    """
    anti = 0.5 + 0.5 * (cos_min - cmu) / (1 - cmu)
    vert = np.clip(-R[:, 2, 0], 1e-3, 1.0)
    y = R[:, :, 1]
    v = com - tcp
    v -= np.einsum("ni,ni->n", v, y)[:, None] * y
    arm = np.linalg.norm(v[:, :2], axis=1)
    torque = 1.0 / (1.0 + (arm / 0.03) ** 2)
    margin = 1 - 0.15 * np.clip((width - 0.06) / 0.02, 0, 1)
    overlap = 0.9 + 0.1 * np.clip((depth_pc - 0.015) / 0.015, 0, 1)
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


def _top_per_object(obj: NDArray[np.intp], score: FloatArray, k: int) -> NDArray[np.intp]:
    """Indices of the ``k`` best-scoring grasps of each object, best first overall."""
    order = np.lexsort((-score, obj))
    rank = np.empty_like(order)
    starts = np.r_[0, np.flatnonzero(np.diff(obj[order])) + 1]
    counts = np.diff(np.r_[starts, len(order)])
    rank[order] = np.arange(len(order)) - np.repeat(starts, counts)
    sel = np.flatnonzero(rank < k)
    return sel[np.argsort(-score[sel], kind="stable")]
