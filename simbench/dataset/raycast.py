"""Exact line-mesh intersection for many parallel lines at once (pure numpy).

All lines of one *group* share a direction: the y axis of a rotation ``R`` (the closing axis
of a grasp frame). In the group's frame ``p' = Rᵀ p`` a line is a point ``(x', z')`` of the
plane ⊥ y' and a triangle is a 2-D triangle; the line crosses the triangle when the point
lies inside it (edge functions of one sign, edges included), at

    y' = (w_a y_a + w_b y_b + w_c y_c) / (w_a + w_b + w_c)

with the edge functions ``w`` (barycentric weights up to scale). Only (line, triangle) pairs
that share a cell of a uniform 2-D grid over the triangles' bounding boxes are tested, so a
query costs a few triangles instead of all of them.

:func:`parallel_line_hits` returns, per line, the first ``max_hits`` crossings sorted by y'
(NaN-padded) with the outward face normal of each crossing in the group frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["PreparedMesh", "parallel_line_hits", "prepare_mesh"]

FloatArray = NDArray[np.float64]
CELL = 0.0025  # grid cell (m) of the triangle binning


@dataclass(frozen=True)
class PreparedMesh:
    """A closed triangle mesh with outward unit face normals (non-degenerate faces only)."""

    vertices: FloatArray          # (V, 3)
    faces: NDArray[np.int64]      # (F, 3), counter-clockwise seen from outside
    normals: FloatArray           # (F, 3) outward unit normals


def prepare_mesh(vertices: FloatArray, faces: NDArray[np.integer]) -> PreparedMesh:
    """Orient the faces outward (positive signed volume) and drop zero-area faces."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    if np.einsum("ij,ij->", a, np.cross(b, c)) < 0:
        f = f[:, ::-1].copy()
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-14
    return PreparedMesh(v, f[ok], n[ok] / norm[ok, None])


def parallel_line_hits(mesh: PreparedMesh, R: FloatArray, group: NDArray[np.integer],
                       points: FloatArray, max_hits: int = 8,
                       cell: float | None = None) -> tuple[FloatArray, FloatArray]:
    """Crossings of lines ``{points[l] + s·R[group[l]][:, 1]}`` with the mesh.

    ``R`` (G, 3, 3) rotations, ``group`` (L,) the rotation of each line, ``points`` (L, 3)
    a point of each line in the mesh frame. Returns ``y`` (L, max_hits): the crossing
    parameters ``s`` (the y' coordinate relative to ``points[l]``) sorted ascending, NaN
    padded; and ``n`` (L, max_hits, 3): the outward normal of each crossed face in the
    line's group frame (``Rᵀ n``).
    """
    cell = CELL if cell is None else cell
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    group = np.asarray(group, dtype=np.int64)
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    L = len(P)
    ys = np.full((L, max_hits), np.nan)
    ns = np.full((L, max_hits, 3), np.nan)
    if L == 0 or len(mesh.faces) == 0:
        return ys, ns
    q = np.einsum("lji,lj->li", R[group], P)                 # line points in group frames
    used = np.unique(group)
    # Process the groups in chunks so the (group, face) arrays stay small.
    chunk = max(1, int(2_000_000 // max(len(mesh.faces), 1)))
    for s in range(0, len(used), chunk):
        gs = used[s:s + chunk]
        sel = np.flatnonzero(np.isin(group, gs))
        _cast_chunk(mesh, R, gs, group[sel], q[sel], sel, ys, ns, max_hits, cell)
    return ys, ns


def _cast_chunk(mesh: PreparedMesh, R: FloatArray, gs: NDArray[np.int64], lg: NDArray[np.int64],
                lq: FloatArray, lidx: NDArray[np.intp], ys: FloatArray, ns: FloatArray,
                max_hits: int, cell: float) -> None:
    G, F = len(gs), len(mesh.faces)
    local = np.searchsorted(gs, lg)                            # chunk-local group of each line
    vr = np.einsum("vi,gij->gvj", mesh.vertices, R[gs])        # (G, V, 3) vertices in frames
    tri = vr[:, mesh.faces].reshape(G * F, 3, 3)               # flat (group, face)
    tx, ty, tz = tri[..., 0], tri[..., 1], tri[..., 2]
    lo_x, hi_x = tx.min(-1), tx.max(-1)
    lo_z, hi_z = tz.min(-1), tz.max(-1)
    ox, oz = lo_x.min() - cell, lo_z.min() - cell
    nx = int(np.floor((hi_x.max() - ox) / cell)) + 2
    nz = int(np.floor((hi_z.max() - oz) / cell)) + 2
    i0 = np.floor((lo_x - ox) / cell).astype(np.int64)
    j0 = np.floor((lo_z - oz) / cell).astype(np.int64)
    ci = np.floor((hi_x - ox) / cell).astype(np.int64) - i0 + 1
    cj = np.floor((hi_z - oz) / cell).astype(np.int64) - j0 + 1
    cnt = ci * cj
    tid = np.repeat(np.arange(G * F), cnt)                     # (pairs,) flat (group, face)
    k = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cjr = cj[tid]
    key = (tid // F) * (nx * nz) + (i0[tid] + k // cjr) * nz + (j0[tid] + k % cjr)
    order = np.argsort(key, kind="stable")
    key, tid = key[order], tid[order]
    # Each line's cell and the triangles binned there.
    li = np.floor((lq[:, 0] - ox) / cell).astype(np.int64)
    lj = np.floor((lq[:, 2] - oz) / cell).astype(np.int64)
    inside = (li >= 0) & (li < nx) & (lj >= 0) & (lj < nz)
    lkey = local * (nx * nz) + np.clip(li, 0, nx - 1) * nz + np.clip(lj, 0, nz - 1)
    start = np.searchsorted(key, lkey, "left")
    m = np.where(inside, np.searchsorted(key, lkey, "right") - start, 0)
    line = np.repeat(np.arange(len(lq)), m)
    t = tid[np.repeat(start, m) + np.arange(int(m.sum())) - np.repeat(np.cumsum(m) - m, m)]
    # Edge functions w_e = A_e·pz + B_e·px + C_e of edges (1,2), (2,0), (0,1), precomputed.
    # Edge by edge: a pair whose first two values already differ in sign is dropped before
    # the third is computed (most candidate pairs miss their triangle).
    a_i, a_j = (1, 2, 0), (2, 0, 1)
    A = tx[:, a_j] - tx[:, a_i]
    B = -(tz[:, a_j] - tz[:, a_i])
    C = -A * tz[:, a_i] - B * tx[:, a_i]
    A, B, C = (np.ascontiguousarray(M.T) for M in (A, B, C))             # (3, GF) each
    eps = 1e-15
    px, pz = lq[line, 0], lq[line, 2]
    w0 = A[0, t] * pz + B[0, t] * px + C[0, t]
    w1 = A[1, t] * pz + B[1, t] * px + C[1, t]
    up, down = (w0 >= -eps) & (w1 >= -eps), (w0 <= eps) & (w1 <= eps)
    two = np.flatnonzero(up | down)
    t, line, px, pz, w0, w1 = t[two], line[two], px[two], pz[two], w0[two], w1[two]
    w2 = A[2, t] * pz + B[2, t] * px + C[2, t]
    w = np.stack([w0, w1, w2], axis=1)                                 # (P, 3)
    hit = (up[two] & (w2 >= -eps)) | (down[two] & (w2 <= eps))
    tot = w.sum(1)
    hit &= np.abs(tot) > 1e-14
    w, tot, t, line = w[hit], tot[hit], t[hit], line[hit]
    y = np.einsum("pe,pe->p", w, ty[t]) / tot - lq[line, 1]
    g = t // F
    # Several faces sharing an edge or vertex crossed at the same point: keep one per face
    # orientation (the normals' y signs), so a crossing is not counted twice.
    nrm = np.einsum("pi,pij->pj", mesh.normals[t % F], R[gs][g])
    side = np.sign(nrm[:, 1])
    order = np.lexsort((y, line))
    line, y, nrm, side = line[order], y[order], nrm[order], side[order]
    dup = np.zeros(len(line), dtype=bool)
    if len(line) > 1:
        dup[1:] = (line[1:] == line[:-1]) & (np.abs(y[1:] - y[:-1]) < 1e-9) & (side[1:] == side[:-1])
    line, y, nrm = line[~dup], y[~dup], nrm[~dup]
    if len(line) == 0:
        return
    first = np.r_[0, np.flatnonzero(np.diff(line)) + 1]
    rank = np.arange(len(line)) - np.repeat(first, np.diff(np.r_[first, len(line)]))
    keep = rank < max_hits
    rows = lidx[line[keep]]
    ys[rows, rank[keep]] = y[keep]
    ns[rows, rank[keep]] = nrm[keep]
