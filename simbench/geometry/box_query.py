"""Exact point-in-box queries for many oriented boxes over one k-d tree of a point cloud.

Box ``b`` of grasp ``n`` is axis-aligned in the grasp's frame (pose ``T_n``: rotation ``R``,
origin ``t``): centre ``c`` and half extents ``h``, so a world point ``p`` is inside when
``|Rᵀ(p − t) − c| ≤ h`` on every axis (:func:`_inside_rows`).

Every box is cut into near-cubic pieces about as thick as its thinnest side. A k-d tree query
gives each piece's nearest cloud point (in C): a piece with no point in its bounding sphere is
empty, one with a point in its inscribed ball a certain hit. Only the rest have their points
listed (one k-d tree of the piece centres against the cloud's) and tested in the grasp frame,
one axis at a time. Pieces sized like a gripper's 20 mm finger keep the grasped object's
surface, 10 mm beside the finger at the pre-shaped opening, out of the finger's spheres, so
the common collision test costs one nearest-neighbour query per piece.

Pure numpy + scipy; :mod:`simbench.geometry.gripper` builds its collision checks and
closing-region measurements on these queries.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["MAX_PIECE", "box_points", "first_hits", "points_in_boxes", "reduce_rows"]

FloatArray = NDArray[np.float64]


def _pieces(half: FloatArray, target: float) -> tuple[FloatArray, FloatArray, NDArray[np.int_]]:
    """Cut a box of half extents ``half`` (3,) into a grid of ≤ ``target``-sized pieces.

    Returns the piece centre offsets ``(P, 3)`` (C order over the grid), the piece half
    extents ``(3,)`` and the grid shape ``(3,)``. Near-cubic pieces keep each piece's
    bounding sphere tight around it.
    """
    counts = np.maximum(1, np.ceil(2 * half / target - 1e-9)).astype(int)
    ph = half / counts
    axes = [(-half[k] + ph[k] * (2 * np.arange(counts[k]) + 1)) for k in range(3)]
    offs = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return offs, ph, counts


# Pairs per block of _inside_rows: its ~20 float64 columns of 2¹⁴ (2.6 MB) stay in cache
# (2¹⁴ was 1.5× faster than one block of 10⁶ pairs on GA-Grasp's listings).
_BLOCK = 1 << 14

# Largest piece edge (m) when a gripper box is cut for k-d tree listing (_piece_spheres), and
# the smallest: a box thinner than that (a slab between two close depths) is not cut into
# slivers, its pieces' spheres just reach past it.
MAX_PIECE = 0.06
MIN_PIECE = 0.005
# box_points lists every point of its boxes, and a point near several pieces is listed once
# per piece: pieces twice the thinnest side list fewer pairs in all. On GA-Grasp's general
# table4 frames its detect() took 0.72 s of CPU per frame at scale 1, 0.65 s at 1.5–4.
_LIST_SCALE = 2.0


def _layout(hmax: FloatArray, max_piece: float, scale: float = 1.0
            ) -> tuple[FloatArray, FloatArray, NDArray[np.int_]]:
    """:func:`_pieces` about ``scale`` times as big as the box's thinnest side, within
    ``[MIN_PIECE, max_piece]``: at ``scale`` 1 their bounding spheres stay close to the box, so
    nearby surfaces (the target 1 cm beside a finger) fall outside them and cost nothing."""
    target = min(max_piece, max(MIN_PIECE, scale * 2.0 * float(hmax.min())))
    return _pieces(hmax, target * 1.0001)


def _piece_spheres(poses: FloatArray, centres: FloatArray, offs: FloatArray, ph: FloatArray
                   ) -> tuple[FloatArray, float]:
    """World centres ``(N·P, 3)`` of the P pieces ``offs`` (a :func:`_layout`) of each grasp's
    box, and the radius of a piece's bounding sphere.

    ``centres`` ``(N, 3)`` in the grasp frame; one layout, for the largest half extents over
    the N boxes, serves all grasps.
    """
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    local = centres[:, None, :] + offs[None]  # (N, P, 3) piece centres
    # R·local as a stacked matmul (3.7× faster than einsum at these sizes): the centres move
    # by rounding only, and the radius's relative slack covers that.
    world = (local @ R.transpose(0, 2, 1) + t[:, None]).reshape(-1, 3)
    return world, float(np.linalg.norm(ph)) * (1 + 1e-9) + 1e-12


def _inside_rows(poses: FloatArray, grasp: NDArray[np.intp], points: FloatArray, index: NDArray[np.intp],
                 centres: FloatArray, half: FloatArray) -> tuple[NDArray[np.intp], FloatArray]:
    """The pairs ``(grasp, points[index])`` whose point lies in the grasp's box: their rows
    (ascending) and grasp-frame coordinates ``Rᵀ(p − t)`` ``(K, 3)``.

    Each coordinate is ``Σ_j R[j, i]·(p − t)_j`` summed in the order j = 0, 1, 2 from gathered
    (M,) columns, the same floats as ``einsum("nji,nj->ni", R[grasp], p − t[grasp])``, and a
    pair is inside when ``|Rᵀ(p − t) − c| ≤ h`` on all three axes. Pairs go through in blocks
    of ``_BLOCK``, in place, so a block's columns stay in cache.
    """
    cols = np.ascontiguousarray(poses[:, :3, :].transpose(2, 1, 0))  # cols[c, j] = poses[:, j, c]
    xyz = np.ascontiguousarray(points.T)
    c_ax, h_ax = np.ascontiguousarray(centres.T), np.ascontiguousarray(half.T)
    out_rows, out_rel = [np.zeros(0, dtype=np.intp)], [np.zeros((0, 3))]
    for start in range(0, len(grasp), _BLOCK):
        g, idx = grasp[start:start + _BLOCK], index[start:start + _BLOCK]
        d = [xyz[j].take(idx) for j in range(3)]
        for j in range(3):
            d[j] -= cols[3, j].take(g)
        ok = np.ones(g.size, dtype=bool)
        rel: list[FloatArray] = []
        for i in range(3):
            r = cols[i, 0].take(g)
            r *= d[0]
            for j in (1, 2):
                term = cols[i, j].take(g)
                term *= d[j]
                r += term
            off = r - c_ax[i].take(g)
            np.abs(off, out=off)
            inside = off <= h_ax[i].take(g)
            ok &= inside
            rel.append(r)
        keep = np.flatnonzero(ok)
        out_rows.append(keep + start)
        out_rel.append(np.stack([r[keep] for r in rel], axis=1))
    return np.concatenate(out_rows), np.concatenate(out_rel)


def _listed(tree: cKDTree, points: FloatArray, poses: FloatArray, world: FloatArray,
            busy: NDArray[np.intp], radius: float, npc: int, centres: FloatArray,
            half: FloatArray) -> tuple[NDArray[np.intp], FloatArray, NDArray[np.intp]]:
    """The points inside the box listed by the pieces ``busy``: their piece, grasp-frame
    position and index in ``points``.

    One k-d tree of the piece centres against the cloud's gives every (piece, point) pair
    within ``radius`` as flat arrays (``sparse_distance_matrix``), without a Python list per
    piece, in the tree's order (not sorted). A point near several pieces is listed once per
    piece (callers that count dedupe).
    """
    if busy.size == 0:
        return busy, np.zeros((0, 3)), busy
    pairs = cKDTree(world[busy]).sparse_distance_matrix(tree, radius, output_type="ndarray")
    piece = busy[pairs["i"]]
    rows, rel = _inside_rows(poses, piece // npc, points, pairs["j"], centres, half)
    return piece[rows], rel, pairs["j"][rows]


def points_in_boxes(tree: cKDTree, points: FloatArray, poses: FloatArray, centres: FloatArray,
                     half: FloatArray, *, count: bool,
                     max_piece: float = MAX_PIECE) -> NDArray[np.int64]:
    """Per grasp: number of points inside its boxes (``count``) or a 0/1 hit flag
    (:func:`first_hits` ``>= 0``).

    ``centres``/``half`` are ``(N, B, 3)`` in the grasp frame. Box type ``b`` is cut into
    pieces laid out for the largest extents over N (so one k-d tree query serves all grasps);
    a listed point counts when it is inside the grasp's own box and when the piece that lists
    it is the grid cell it falls in (so each point counts once).
    """
    if not count:
        return (first_hits(tree, points, poses, centres, half, max_piece=max_piece) >= 0).astype(np.int64)
    n, nb = centres.shape[:2]
    out = np.zeros(n, dtype=np.int64)
    if n == 0 or len(points) == 0:
        return out
    for b in range(nb):
        hmax = half[:, b].max(axis=0)
        offs, ph, grid = _layout(hmax, max_piece)
        world, radius = _piece_spheres(poses, centres[:, b], offs, ph)
        npc = int(np.prod(grid))
        dist, _ = tree.query(world, k=1, distance_upper_bound=radius)
        busy = np.flatnonzero(np.isfinite(dist))
        piece, rel, _ = _listed(tree, points, poses, world, busy, radius, npc, centres[:, b], half[:, b])
        grasp = piece // npc
        cell = np.floor((rel - centres[grasp, b] + hmax) / (2 * ph)).astype(np.int64)
        cell = np.clip(cell, 0, grid - 1)
        out += np.bincount(grasp[np.ravel_multi_index(cell.T, grid) == piece % npc], minlength=n)
    return out


def first_hits(tree: cKDTree, points: FloatArray, poses: FloatArray, centres: FloatArray,
               half: FloatArray, hint: NDArray[np.intp] | None = None,
               max_piece: float = MAX_PIECE) -> NDArray[np.intp]:
    """Per grasp: the index of a point inside one of its boxes ``(N, B, 3)``, −1 where none is.

    ``hint`` ``(N,)`` names a point per grasp to test first (−1: none), e.g. the one that hit
    a neighbouring pose: a grasp it hits needs no k-d tree query. Which point is returned
    may depend on the hint; whether one is (−1 or not) does not.
    """
    n, nb = centres.shape[:2]
    hit = np.full(n, -1, dtype=np.intp)
    if n == 0 or len(points) == 0:
        return hit
    if hint is not None:
        for b in range(nb):
            g = np.flatnonzero((hint >= 0) & (hit < 0))
            rows, _ = _inside_rows(poses, g, points, hint[g], centres[:, b], half[:, b])
            hit[g[rows]] = hint[g[rows]]
    for b in range(nb):
        # One piece layout per box type, from the largest extents over all N grasps (a grasp's
        # pieces do not depend on which other grasps are still tested).
        hmax = half[:, b].max(axis=0)
        # A hit is final: later boxes test only the grasps that are still free.
        sub = np.flatnonzero(hit < 0)
        if sub.size == 0:
            break
        offs, ph, grid = _layout(hmax, max_piece)
        world, radius = _piece_spheres(poses[sub], centres[sub, b], offs, ph)
        npc = int(np.prod(grid))
        dist, nearest = tree.query(world, k=1, distance_upper_bound=radius)
        found = np.full(sub.size, -1, dtype=np.intp)
        if np.allclose(half[:, b], hmax):
            # A point in a piece's inscribed ball lies in the box: a hit without listing.
            ball = np.flatnonzero(dist <= float(ph.min()))
            found[ball // npc] = nearest[ball]
        # A piece's nearest point inside its grasp's box is a hit without listing too;
        # a grasp with a hit lists none of its pieces.
        near = np.flatnonzero(np.isfinite(dist) & (np.repeat(found, npc) < 0))
        rows, _ = _inside_rows(poses[sub], near // npc, points, nearest[near], centres[sub, b], half[sub, b])
        found[near[rows] // npc] = nearest[near[rows]]
        busy = np.flatnonzero(np.isfinite(dist) & (np.repeat(found, npc) < 0))
        piece, _, point = _listed(tree, points, poses[sub], world, busy, radius, npc,
                                  centres[sub, b], half[sub, b])
        found[piece // npc] = point
        hit[sub] = found
    return hit


def box_points(points: FloatArray, poses: FloatArray, centres: FloatArray, half: FloatArray,
               tree: cKDTree) -> tuple[NDArray[np.intp], FloatArray]:
    """The points inside one grasp-frame box per grasp: ``(grasp index, grasp-frame position)``.

    ``centres``/``half`` ``(N, 3)``; the box is listed by pieces laid out for the largest
    extents (as in the collision check). Rows come in no particular order, and a point near
    several pieces may appear more than once (min/max reductions do not mind: :func:`reduce_rows`).
    """
    hmax = half.max(axis=0)
    offs, ph, grid = _layout(hmax, MAX_PIECE, _LIST_SCALE)
    world, radius = _piece_spheres(poses, centres, offs, ph)
    npc = int(np.prod(grid))
    # Only the pieces that overlap the grasp's own box (narrower than the layout's where its
    # extents are smaller) can hold its points. No nearest-point pre-test: most pieces of a
    # closing region hold points, and an empty piece adds no pair to the listing.
    overlap = np.all(np.abs(offs)[None] - ph <= half[:, None] * (1 + 1e-9) + 1e-12, axis=-1)
    piece, rel, _ = _listed(tree, points, poses, world, np.flatnonzero(overlap), radius, npc, centres, half)
    return piece // npc, rel


def reduce_rows(ufunc: np.ufunc, rows: NDArray[np.intp], values: FloatArray, n: int,
                empty: float) -> FloatArray:
    """``(n,)`` ``ufunc``-reduction (``np.minimum`` or ``np.maximum``) of ``values`` per row id, ``empty`` elsewhere.

    ``rows`` may come in any order (``ufunc.at`` with the reduction's identity, ±∞, as start).
    """
    if ufunc not in (np.minimum, np.maximum):
        raise ValueError(f"reduce_rows takes np.minimum or np.maximum, got {ufunc}")
    out = np.full(n, np.inf if ufunc is np.minimum else -np.inf)
    ufunc.at(out, rows, values)
    out[np.bincount(rows, minlength=n) == 0] = empty
    return out
