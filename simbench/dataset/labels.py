"""Object-level grasp labels (GA-Grasp Appendix A.2.2, after GraspNet-1Billion), cached.

For one object mesh, in its own frame:

1. **grasp points**: the surface sampled densely (~1 mm², area-weighted, seeded by the mesh
   hash) and voxel-downsampled (``voxel``, default 10 mm): per occupied voxel the sample
   nearest the voxel's sample mean, so the points spread evenly over the surface;
2. **views**: ``n_views`` approach directions spread evenly over the sphere (Fibonacci
   lattice); approach ``a = −view``. A view whose approach leaves the surface
   (``a·n > 0.1``: the palm would come from inside the surface's tangent plane) is skipped;
3. **grid** ``A × D``: ``n_angles`` in-plane angles over 180° (the closing axis turns about
   the approach, :func:`simbench.geometry.antipodal.grasp_rotations`) × depths
   :data:`~simbench.dataset.protocol.LABEL_DEPTHS` (10–40 mm); the grasp centre is the
   grasp point (GraspNet: ``t`` on the surface, the fingertips ``depth`` beyond it);
4. **width**: the smallest of :data:`~simbench.dataset.protocol.LABEL_WIDTHS` (10–80 mm by
   10 mm, as GraspNet, and 85 mm) whose finger slabs start clear of the object on every closing line and that
   encloses some of it — so neither empty nor colliding there;
5. **force closure** (:mod:`simbench.dataset.force_closure`): the label μ is the lowest of
   0.1, 0.2, …, 1.0 at which the grasp is antipodal; grasps antipodal at none are dropped;
   score ``s = 1.1 − μ`` (eq. 2);
6. the AP gripper must not collide with the object's own samples and must hold some between
   its pads (:class:`~simbench.dataset.protocol.SceneGeometry` checks, as the evaluation).

Labels are stored compactly (point, view, angle, depth indices, width, μ) and cached as
``<cache>/<mesh hash>.npz``; :func:`label_rows` expands them to 17-column GraspNet rows.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GRASP_COLUMNS
from simbench.dataset.force_closure import (
    LineProfile,
    contacts,
    line_profile,
    min_clear_width,
    mu_label,
)
from simbench.dataset.protocol import (
    AP_GEOMETRY,
    LABEL_DEPTHS,
    LABEL_WIDTHS,
    SceneGeometry,
    mesh_key,
)
from simbench.dataset.raycast import PreparedMesh, prepare_mesh
from simbench.files import atomic_path
from simbench.geometry.antipodal import grasp_rotations

__all__ = ["LabelParams", "ObjectLabels", "fibonacci_sphere", "grasp_points", "label_object",
           "label_rows", "load_or_label"]

FloatArray = NDArray[np.float64]
LABEL_VERSION = 2


@dataclass(frozen=True)
class LabelParams:
    voxel: float = 0.015
    n_views: int = 24      # GraspNet uses 300; see docs/dataset.md for the cost
    n_angles: int = 12
    max_approach_normal: float = 0.1
    chunk: int = 12000

    def key(self) -> str:
        return f"v{LABEL_VERSION}-{self.voxel}-{self.n_views}-{self.n_angles}-{self.max_approach_normal}"


@dataclass
class ObjectLabels:
    """Compact labels of one object (object frame)."""

    points: FloatArray          # (P, 3) grasp points
    normals: FloatArray         # (P, 3)
    rotations: FloatArray       # (V·A, 3, 3) grasp rotation of each (view, angle)
    depths: FloatArray          # (D,)
    point: NDArray[np.int32]    # (N,) per label: grasp point index
    rot: NDArray[np.int32]      # (N,) rotation index (view · A + angle)
    depth: NDArray[np.int8]     # (N,) depth index
    width: FloatArray           # (N,) m
    mu: FloatArray              # (N,) lowest antipodal μ

    def __len__(self) -> int:
        return len(self.point)

    def save(self, path: Path) -> None:
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, points=self.points, normals=self.normals,
                                rotations=self.rotations, depths=self.depths, point=self.point,
                                rot=self.rot, depth=self.depth, width=self.width.astype(np.float32),
                                mu=np.round(self.mu * 10).astype(np.int8))

    @classmethod
    def load(cls, path: Path) -> ObjectLabels:
        z = np.load(path)
        return cls(points=z["points"], normals=z["normals"], rotations=z["rotations"],
                   depths=z["depths"], point=z["point"], rot=z["rot"], depth=z["depth"],
                   width=z["width"].astype(np.float64), mu=z["mu"].astype(np.float64) / 10)


def fibonacci_sphere(n: int) -> FloatArray:
    """(n, 3) unit vectors spread evenly over the sphere (golden-angle spiral)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(np.maximum(0.0, 1 - z * z))
    phi = np.pi * (3 - np.sqrt(5)) * k
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)


def grasp_points(mesh: PreparedMesh, voxel: float) -> tuple[FloatArray, FloatArray]:
    """Voxel-downsampled surface points and normals (step 1)."""
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = int(np.clip(area.sum() / 1e-6, 2000, 100000))
    rng = np.random.default_rng(int(mesh_key(v, f, "points")[:8], 16))
    face = rng.choice(len(f), size=n, p=area / area.sum())
    r = rng.random((n, 2))
    fold = r.sum(1) > 1
    r[fold] = 1 - r[fold]
    pts = a[face] + r[:, :1] * (b - a)[face] + r[:, 1:] * (c - a)[face]
    cell = np.floor(pts / voxel).astype(np.int64)
    _, inv = np.unique(cell, axis=0, return_inverse=True)
    inv = inv.ravel()
    nvox = inv.max() + 1
    mean = np.zeros((nvox, 3))
    np.add.at(mean, inv, pts)
    mean /= np.bincount(inv, minlength=nvox)[:, None]
    dist = np.linalg.norm(pts - mean[inv], axis=1)
    order = np.lexsort((dist, inv))
    first = order[np.r_[0, np.flatnonzero(np.diff(inv[order])) + 1]]
    return pts[first], mesh.normals[face[first]]


def label_object(vertices: FloatArray, faces: NDArray[np.integer],
                 params: LabelParams = LabelParams()) -> ObjectLabels:
    """Generate the labels of one object mesh (steps 1–6 of the module doc)."""
    g = AP_GEOMETRY
    mesh = prepare_mesh(vertices, faces)
    pts, nrm = grasp_points(mesh, params.voxel)
    views = fibonacci_sphere(params.n_views)
    rots = grasp_rotations(-views, params.n_angles)                   # (V·A, 3, 3)
    A, D = params.n_angles, len(LABEL_DEPTHS)
    # Candidate (point, view) pairs whose approach comes from outside the surface.
    ok_pv = (-views @ nrm.T).T <= params.max_approach_normal           # (P, V)
    pi, vi = np.nonzero(ok_pv)
    cand_p = np.repeat(pi, A)
    cand_r = np.repeat(vi, A) * A + np.tile(np.arange(A), len(pi))
    # Rotation-major order: a chunk then spans few rotations, each binned once.
    order = np.argsort(cand_r, kind="stable")
    cand_p, cand_r = cand_p[order], cand_r[order]
    single = SceneGeometry.build([mesh], np.eye(4)[None], np.zeros(1, dtype=np.int64), -10.0)
    # One set of closing lines serves every depth: the levels of all depths' pad spans.
    d_hi = float(LABEL_DEPTHS.max())
    union_pad = d_hi - float(LABEL_DEPTHS.min()) + g.pad_length
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("point", "rot", "depth", "width", "mu")}
    step = max(1, params.chunk // D)
    for s in range(0, len(cand_p), step):
        cp, cr = cand_p[s:s + step], cand_r[s:s + step]
        n = len(cp)
        u = line_profile(mesh, rots, pts[cp], np.full(n, d_hi), union_pad, group=cr)
        x = u.xz[..., 0]
        masks = [u.mask & (x >= d - g.pad_length - 1e-9) & (x <= d + 1e-9) for d in LABEL_DEPTHS]
        prof = LineProfile(np.tile(u.xz, (D, 1, 1)), np.concatenate(masks),
                           np.tile(u.y, (D, 1, 1)), np.tile(u.n, (D, 1, 1, 1)))
        cp, cr = np.tile(cp, D), np.tile(cr, D)
        cd = np.repeat(np.arange(D), n)
        depth = LABEL_DEPTHS[cd]
        # Only grasps with some crossing inside the stroke can enclose anything.
        near = np.any((np.abs(prof.y) < g.max_opening / 2) & prof.mask[..., None], axis=(1, 2))
        width = np.full(len(near), np.nan)
        sel = np.flatnonzero(near)
        width[sel] = min_clear_width(LineProfile(prof.xz[sel], prof.mask[sel], prof.y[sel], prof.n[sel]),
                                     LABEL_WIDTHS, g.finger_thickness)
        ok = np.isfinite(width)
        if not ok.any():
            continue
        idx = np.flatnonzero(ok)
        sub = LineProfile(prof.xz[idx], prof.mask[idx], prof.y[idx], prof.n[idx])
        res = contacts(sub, width[idx], g.finger_thickness)
        mu = mu_label(res.mu_needed)
        keep = np.isfinite(mu) & res.valid
        idx, mu = idx[keep], mu[keep]
        if len(idx) == 0:
            continue
        poses = np.tile(np.eye(4), (len(idx), 1, 1))
        poses[:, :3, :3] = rots[cr[idx]]
        poses[:, :3, 3] = pts[cp[idx]]
        fine = single.collision_free(poses, width[idx], depth[idx])
        fine[fine] = single.non_empty(poses[fine], width[idx][fine], depth[idx][fine])
        for k, v in (("point", cp[idx]), ("rot", cr[idx]), ("depth", cd[idx]),
                     ("width", width[idx]), ("mu", mu)):
            out[k].append(v[fine])
    cat = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in out.items()}
    return ObjectLabels(points=pts, normals=nrm, rotations=rots, depths=LABEL_DEPTHS.copy(),
                        point=cat["point"].astype(np.int32), rot=cat["rot"].astype(np.int32),
                        depth=cat["depth"].astype(np.int8), width=cat["width"].astype(np.float64),
                        mu=cat["mu"].astype(np.float64))


def load_or_label(vertices: FloatArray, faces: NDArray[np.integer], cache: Path | None,
                  params: LabelParams = LabelParams()) -> ObjectLabels:
    """Labels of a mesh from ``cache/<hash>.npz``, generating and caching them if missing."""
    if cache is None:
        return label_object(vertices, faces, params)
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{mesh_key(vertices, faces, params.key())}.npz"
    if path.is_file():
        try:
            return ObjectLabels.load(path)
        except (OSError, ValueError, KeyError):
            pass  # a torn file from a killed run: regenerate
    labels = label_object(vertices, faces, params)
    labels.save(path)
    return labels


def label_rows(labels: ObjectLabels, pose: FloatArray | None = None,
               object_id: int = -1, height: float = AP_GEOMETRY.pad_width) -> FloatArray:
    """(N, 17) GraspNet rows of the labels, moved by ``pose`` (world_T_object) if given."""
    n = len(labels)
    R = labels.rotations[labels.rot]
    t = labels.points[labels.point]
    if pose is not None:
        R = np.einsum("ij,njk->nik", pose[:3, :3], R)
        t = t @ pose[:3, :3].T + pose[:3, 3]
    rows = np.empty((n, GRASP_COLUMNS))
    rows[:, 0] = 1.1 - labels.mu
    rows[:, 1] = labels.width
    rows[:, 2] = height
    rows[:, 3] = labels.depths[labels.depth]
    rows[:, 4:13] = R.reshape(n, 9)
    rows[:, 13:16] = t
    rows[:, 16] = object_id
    return rows
