"""True meshes in the world frame: surface samples, and closing lines cut with the mesh."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simbench.api.detector import Mesh

__all__ = ["WorldMesh", "line_grid_hits", "sample_surface", "world_mesh"]

FloatArray = NDArray[np.float64]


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



def line_grid_hits(m: WorldMesh, R: FloatArray, origin: FloatArray, x0: FloatArray,
                   levels: FloatArray, offsets: FloatArray,
                   max_hits: int = 8) -> tuple[FloatArray, FloatArray]:
    """Hits of the mesh along lines ∥ y' on a grid ``x' = x0 + levels[k]``, ``z' = offsets[o]``.

    Frame coordinates are ``p' = Rᵀ (p − origin)`` for each of the G frames ``R``; ``levels``
    is evenly spaced. In the plane ⊥ y' a line is a point ``p`` and a face a 2-D triangle
    ``(a, b, c)``: the line hits it when the edge functions ``w_a = (c − b) × (p − b)``,
    ``w_b = (a − c) × (p − c)``, ``w_c = (b − a) × (p − a)`` share a sign (edges count), at
    ``y' = (w_a y_a + w_b y_b + w_c y_c) / (w_a + w_b + w_c)``. Only (line, face) pairs
    whose face bounding box contains the line point are tested.

    Returns, per line ``l = k·n_offsets + o``, the first ``max_hits`` hits sorted by y':
    ``y'`` and ``n·y'`` of the hit face (outward normal), both (G, L, max_hits), NaN-padded.
    """
    G, nL, nO = len(R), len(levels), len(offsets)
    tri = np.matmul(m.vertices - origin, R)[:, m.faces]            # (G, F, 3 verts, 3)
    fx, fz = tri[..., 0], tri[..., 2]
    ny_face = np.einsum("fi,gi->gf", m.normals, R[:, :, 1])        # (G, F)
    step = float(levels[1] - levels[0]) if nL > 1 else 1.0
    rel_lo = (fx.min(-1) - x0[:, None] - levels[0]) / step
    rel_hi = (fx.max(-1) - x0[:, None] - levels[0]) / step
    k_lo = np.clip(np.ceil(rel_lo - 1e-9), 0, nL).astype(np.int64)
    k_hi = np.clip(np.floor(rel_hi + 1e-9), -1, nL - 1).astype(np.int64)
    gs, fs, ks, os_ = [], [], [], []
    for o, off in enumerate(offsets):
        g, f = np.nonzero((fz.min(-1) <= off + 1e-9) & (fz.max(-1) >= off - 1e-9) & (k_hi >= k_lo))
        cnt = k_hi[g, f] - k_lo[g, f] + 1
        start = np.repeat(np.cumsum(cnt) - cnt, cnt)
        gs.append(np.repeat(g, cnt))
        fs.append(np.repeat(f, cnt))
        ks.append(np.repeat(k_lo[g, f], cnt) + np.arange(int(cnt.sum())) - start)
        os_.append(np.full(int(cnt.sum()), o))
    g, f, k, o = (np.concatenate(v) for v in (gs, fs, ks, os_))
    T = tri[g, f]                                                   # (P, 3, 3)
    px, pz = x0[g] + levels[k], offsets[o]
    ax, az, ay = T[..., 0], T[..., 2], T[..., 1]

    def edge(i: int, j: int) -> FloatArray:  # (q_j − q_i) × (p − q_i)
        return (ax[:, j] - ax[:, i]) * (pz - az[:, i]) - (az[:, j] - az[:, i]) * (px - ax[:, i])

    wa, wb, wc = edge(1, 2), edge(2, 0), edge(0, 1)
    tot = wa + wb + wc
    eps = 1e-12
    hit = (((wa >= -eps) & (wb >= -eps) & (wc >= -eps)) | ((wa <= eps) & (wb <= eps) & (wc <= eps)))
    hit &= np.abs(tot) > 1e-10                     # faces seen edge-on (parallel to the line)
    y = (wa * ay[:, 0] + wb * ay[:, 1] + wc * ay[:, 2])[hit] / tot[hit]
    line = (g * (nL * nO) + k * nO + o)[hit]
    nyh = ny_face[g, f][hit]
    order = np.lexsort((y, line))
    line, y, nyh = line[order], y[order], nyh[order]
    first = np.r_[0, np.flatnonzero(np.diff(line)) + 1]
    rank = np.arange(len(line)) - np.repeat(first, np.diff(np.r_[first, len(line)]))
    keep = rank < max_hits
    ys = np.full((G * nL * nO, max_hits), np.nan)
    ns = np.full((G * nL * nO, max_hits), np.nan)
    ys[line[keep], rank[keep]] = y[keep]
    ns[line[keep], rank[keep]] = nyh[keep]
    return ys.reshape(G, nL * nO, max_hits), ns.reshape(G, nL * nO, max_hits)
