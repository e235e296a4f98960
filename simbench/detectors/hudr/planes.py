"""DBSCAN clustering, the cluster consistency check and RANSAC plane extraction (Yin et al.).

HUDR (Yin et al., Appl. Sci. 2022, 12, 7573, §2.2–2.3) cleans each segmented instance's
point cloud with DBSCAN (Ester et al. 1996; the paper's Algorithm 1) and extracts its top
plane with RANSAC (Fischler & Bolles 1981; the paper's Algorithm 2, n = 3 points per
hypothesis, k = 1000 iterations, inlier threshold t = 3 mm, ties on the inlier count broken
by the smaller sum of inlier distances).

DBSCAN here is exact and written on scipy's k-d tree (scikit-learn is not a dependency):
a point is *core* when its closed ``eps``-ball holds ≥ ``min_pts`` points (itself included,
scikit-learn's convention); clusters are the connected components of the graph of core
points joined when within ``eps``; a non-core point within ``eps`` of a core point joins the
cluster of its nearest core point; the rest is noise (label −1). Cluster numbering is by
decreasing size, so the result does not depend on the order of the points.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["Plane", "dbscan", "consistent_cluster", "ransac_plane", "fit_plane_lsq"]

FloatArray = NDArray[np.float64]

RANSAC_N = 3          # points per hypothesis (Yin et al., Algorithm 2)
RANSAC_K = 1000       # iterations (Yin et al., Algorithm 2)
RANSAC_T = 0.003      # inlier distance threshold, 3 mm (Yin et al., Algorithm 2)


def dbscan(points: FloatArray, eps: float, min_pts: int) -> NDArray[np.intp]:
    """DBSCAN labels ``(N,)``: 0, 1, … by decreasing cluster size, −1 for noise."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(P)
    labels = np.full(n, -1, dtype=np.intp)
    if n == 0:
        return labels
    tree = cKDTree(P)
    counts = tree.query_ball_point(P, eps, return_length=True)
    core = np.flatnonzero(counts >= min_pts)
    if core.size == 0:
        return labels
    pairs = cKDTree(P[core]).query_pairs(eps, output_type="ndarray")
    m = core.size
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
    _, comp = connected_components(graph, directed=False)
    # Renumber components by decreasing size (ties: smallest first core index).
    sizes = np.bincount(comp)
    order = np.lexsort((np.arange(sizes.size), -sizes))
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    labels[core] = rank[comp]
    border = np.setdiff1d(np.arange(n), core, assume_unique=True)
    if border.size:
        dist, near = cKDTree(P[core]).query(P[border], k=1, distance_upper_bound=eps)
        ok = np.isfinite(dist)
        labels[border[ok]] = labels[core[near[ok]]]
    return labels


def consistent_cluster(labels: NDArray[np.intp], min_size: int,
                       dominance: float = 0.8) -> tuple[bool, list[NDArray[np.intp]]]:
    """The paper's consistency check on one instance, and the clusters it keeps.

    Yin et al. (Fig. 2, ① vs ②) compare the number of instances from the segmenter with the
    number of DBSCAN clusters. Per instance that means: DBSCAN should find exactly one
    cluster. Here an instance is *consistent* when its largest cluster holds ≥ ``dominance``
    of the clustered points; clusters smaller than ``min_size`` are dropped as noise either
    way. Returns ``(consistent, clusters)``: the largest cluster alone when consistent,
    otherwise every cluster of ≥ ``min_size`` points (index arrays into ``labels``), which
    the caller treats as separate instances (the segmenter merged objects).
    """
    lab = np.asarray(labels)
    good = lab[lab >= 0]
    if good.size == 0:
        return False, []
    sizes = np.bincount(good)
    big = np.flatnonzero(sizes >= min_size)
    if big.size == 0:
        return False, []
    ok = sizes[0] >= dominance * good.size
    keep = big[:1] if ok else big
    return bool(ok), [np.flatnonzero(lab == k) for k in keep]


@dataclass(frozen=True)
class Plane:
    """Plane ``n·x + d = 0`` (unit ``n``) with its RANSAC inliers (indices into the input)."""

    normal: FloatArray
    offset: float
    inliers: NDArray[np.intp]
    sum_distance: float

    def distance(self, points: FloatArray) -> FloatArray:
        """Signed distances ``n·p + d`` of ``points`` (N, 3)."""
        return np.asarray(points, dtype=np.float64) @ self.normal + self.offset


def _distinct_triples(n: int, k: int, rng: np.random.Generator) -> NDArray[np.intp]:
    """``(k, 3)`` index triples, each of three distinct points drawn uniformly from ``n``.

    Rows with a repeated index are redrawn (rejection sampling, vectorised)."""
    s = rng.integers(0, n, size=(k, RANSAC_N))
    while True:
        bad = (s[:, 0] == s[:, 1]) | (s[:, 0] == s[:, 2]) | (s[:, 1] == s[:, 2])
        if not bad.any():
            return s
        s[bad] = rng.integers(0, n, size=(int(bad.sum()), RANSAC_N))


def ransac_plane(points: FloatArray, rng: np.random.Generator, k: int = RANSAC_K,
                 t: float = RANSAC_T, batch: int = 250, axis: FloatArray | None = None,
                 max_angle_deg: float = 90.0) -> Plane | None:
    """The paper's Algorithm 2: best of ``k`` 3-point plane hypotheses.

    Hypothesis ``i`` through ``p1, p2, p3``: ``n = (p2 − p1) × (p3 − p1) / ‖·‖``,
    ``d = −n·p1``; inliers are the points with ``|n·p + d| < t``. The best hypothesis has
    the most inliers; equal counts go to the smaller sum of inlier distances. Collinear
    samples (‖n‖ < 1e-12) are skipped, and so (ours, optional) are hypotheses whose normal is
    more than ``max_angle_deg`` from ``axis``. The three sample points are counted as inliers
    (distance 0); the paper leaves them out, which shifts every count by the same 3.
    Returns None for fewer than 3 points or when every sample is degenerate.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(P) < RANSAC_N:
        return None
    samples = _distinct_triples(len(P), k, rng)
    best: tuple[int, float, int, FloatArray, float] | None = None   # (count, sum, i, n, d)
    for s in range(0, k, batch):
        idx = samples[s:s + batch]
        a, b, c = P[idx[:, 0]], P[idx[:, 1]], P[idx[:, 2]]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n, axis=1)
        ok = norm > 1e-12
        n = n / np.where(ok, norm, 1.0)[:, None]
        if axis is not None:
            ok &= np.abs(n @ axis) >= np.cos(np.deg2rad(max_angle_deg))
        d = -np.einsum("ij,ij->i", n, a)
        dist = np.abs(P @ n.T + d)                                # (N, B)
        inl = dist < t
        count = np.where(ok, inl.sum(0), -1)
        total = np.where(inl, dist, 0.0).sum(0)
        # Lexicographic best within the batch: most inliers, then the smallest sum.
        j = int(np.lexsort((total, -count))[0])
        cand = (int(count[j]), float(total[j]), s + j, n[j], float(d[j]))
        if best is None or cand[0] > best[0] or (cand[0] == best[0] and cand[1] < best[1]):
            best = cand
    if best is None or best[0] < RANSAC_N:
        return None
    _, total, _, n, d = best
    inliers = np.flatnonzero(np.abs(P @ n + d) < t)
    return Plane(normal=n, offset=d, inliers=inliers, sum_distance=total)


def fit_plane_lsq(points: FloatArray) -> tuple[FloatArray, float]:
    """Least-squares plane through ``points``: ``n`` = smallest principal axis, ``d = −n·p̄``."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    c = P.mean(0)
    _, _, vt = np.linalg.svd(P - c, full_matrices=False)
    n = vt[-1]
    return n, float(-n @ c)
