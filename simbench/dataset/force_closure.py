"""Two-contact force closure (antipodal test) of parallel-jaw grasps on a mesh.

Grasp frame as in docs/conventions.md: x approach, y closing, z = x × y, centre ``t``,
fingertips at ``x = depth``, fingers at ``y = ±width/2``. The fingers close along y; the pads cover
``x ∈ [depth − pad_length, depth]`` and ``|z| ≤ pad_width/2``.

**Contacts** are found by casting *closing lines* through the mesh (exact, see
:mod:`raycast`): lines ∥ y at ``z ∈ {−5, 0, +5} mm`` and at the levels ``x = 7.5 mm + k·10 mm``
(k integer, relative to ``t``) that fall inside the pad span, so every depth uses the same
lines. The + finger moves from ``y = +width/2`` toward −y and meets, on each line, the first
crossing below ``width/2``; its *touch* is the line where that crossing is highest (the
first surface the pad meets). The *contact patch* is every line whose crossing lies within
``touch_depth`` (1.5 mm, pad compliance) of the touch; the contact point is the patch's
mean crossing and the contact normal its normalised mean face normal — a soft-finger patch
instead of a single ray, which makes edges and vertices (where one ray's normal is
arbitrary) behave like a real pad touching them. Same for the − finger.

**Antipodal test** (Nguyen 1988; the two-finger force-closure label of Dex-Net, GPD,
PointNetGPD and GraspNet-1Billion): parallel pads squeeze along the closing axis, so the
grasp is in force closure at friction ``μ`` when that axis lies inside both friction cones,
``n₊·ŷ ≥ cos(atan μ)`` and ``−n₋·ŷ ≥ cos(atan μ)`` (with one contact line through both
contacts, as in Dex-Net, this is the "line between the contacts" test). So one number
decides every μ: ``μ_needed = tan(max cone angle)`` (∞ when a normal faces away), and a
grasp is antipodal at μ iff ``μ_needed ≤ μ``. This is the binary force-closure metric; the
wrench-space (Ferrari–Canny) part of Liang et al.'s "enhanced" metric is not computed — the
patch contacts take its place for robustness against single-ray normals.

A grasp is **invalid** (never antipodal) when a finger starts inside the object or in
contact with it (solid within its thickness on a closing line), when a finger meets no
surface, or when a contact normal does not face its finger.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from simbench.dataset.raycast import PreparedMesh, parallel_line_hits

__all__ = ["ContactResult", "LineProfile", "closing_lines", "contacts", "force_closure_mu",
           "line_profile", "min_clear_width", "mu_label"]

FloatArray = NDArray[np.float64]
LEVEL_STEP = 0.010
LEVEL_PHASE = 0.0075
Z_OFFSETS = (-0.005, 0.0, 0.005)
TOUCH_DEPTH = 0.0015
LABEL_MUS = np.round(np.arange(1, 11) * 0.1, 1)   # GA-Grasp A.2.2: μ = 0.1 … 1.0


def closing_lines(depths: FloatArray, pad_length: float,
                  z_offsets: tuple[float, ...] = Z_OFFSETS) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Per grasp the closing lines' ``(x, z)`` (N, L, 2) and a mask of the real ones (N, L).

    Levels ``x = LEVEL_PHASE + k·LEVEL_STEP`` inside ``[depth − pad_length, depth]``.
    """
    d = np.atleast_1d(np.asarray(depths, dtype=np.float64))
    k_lo = np.ceil((d - pad_length - LEVEL_PHASE) / LEVEL_STEP - 1e-9)
    k_hi = np.floor((d - LEVEL_PHASE) / LEVEL_STEP + 1e-9)
    nmax = int(max(1, (k_hi - k_lo).max() + 1)) if len(d) else 1
    k = k_lo[:, None] + np.arange(nmax)[None]
    ok_x = k <= k_hi[:, None]
    x = LEVEL_PHASE + LEVEL_STEP * k                                   # (N, nx)
    nz = len(z_offsets)
    xz = np.stack([np.repeat(x, nz, axis=1),
                   np.tile(np.asarray(z_offsets, dtype=np.float64), (len(d), nmax))], -1)
    return xz, np.repeat(ok_x, nz, axis=1)


@dataclass
class LineProfile:
    """Crossings of every grasp's closing lines with one mesh (grasp-frame coordinates)."""

    xz: FloatArray            # (N, L, 2) line positions
    mask: NDArray[np.bool_]   # (N, L) real lines
    y: FloatArray             # (N, L, H) crossing y, ascending, NaN padded
    n: FloatArray             # (N, L, H, 3) outward normals in the grasp frame


def line_profile(mesh: PreparedMesh, R: FloatArray, t: FloatArray, depths: FloatArray,
                 pad_length: float, group: NDArray[np.integer] | None = None,
                 max_hits: int = 8) -> LineProfile:
    """Cast the closing lines of grasps ``(R, t, depth)`` (mesh frame) through ``mesh``.

    ``group`` (N,) may name, per grasp, a row of ``R`` (G, 3, 3) shared by many grasps
    (faster: lines of one rotation are cast together); default: one rotation per grasp.
    """
    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    t = np.asarray(t, dtype=np.float64).reshape(-1, 3)
    n = len(t)
    gid = np.arange(n) if group is None else np.asarray(group, dtype=np.int64)
    xz, mask = closing_lines(depths, pad_length)
    L = xz.shape[1]
    Rg = R[gid]                                                          # (N, 3, 3)
    local = np.stack([xz[..., 0], np.zeros_like(xz[..., 0]), xz[..., 1]], -1)  # (N, L, 3)
    pts = t[:, None, :] + np.einsum("nij,nlj->nli", Rg, local)
    rows = np.flatnonzero(mask.ravel())
    y = np.full((n * L, max_hits), np.nan)
    nn = np.full((n * L, max_hits, 3), np.nan)
    if rows.size:
        y[rows], nn[rows] = parallel_line_hits(mesh, R, np.repeat(gid, L)[rows],
                                               pts.reshape(-1, 3)[rows], max_hits)
    used = max(1, int(np.isfinite(y).sum(1).max())) if y.size else 1   # trim unused hit slots
    return LineProfile(xz, mask, y[:, :used].reshape(n, L, used),
                       nn[:, :used].reshape(n, L, used, 3))


def _slabs_clear(p: LineProfile, h: FloatArray, thickness: float) -> NDArray[np.bool_]:
    """(N, K) both finger slabs ``|y| ∈ [h, h + thickness]`` free of solid on every line.

    ``h`` (N or 1, K): half-widths per grasp or shared. A slab is not free when it holds a
    crossing or lies inside the solid: more entries (``n_y < 0``) than exits (``n_y > 0``)
    among the crossings below it. The few crossings of a line are visited one at a time, so
    every test is an (N, L, K) array.
    """
    h = h[:, None, :]                                                    # (N or 1, 1, K)
    ny = p.n[..., 1]
    step = ((ny < 0).astype(np.int8) - (ny > 0))[..., None]              # (N, L, H, 1): +1 in, -1 out
    m = p.mask[..., None]                                                # (N, L, 1)
    shape = p.y.shape[:2] + (h.shape[-1],)
    ok = np.ones((p.y.shape[0], h.shape[-1]), dtype=bool)
    for lo, hi in ((h, h + thickness), (-h - thickness, -h)):
        crossing = np.zeros(shape, bool)                                 # (N, L, K)
        net = np.zeros(shape, np.int8)                                   # entries - exits below lo
        for j in range(p.y.shape[2]):
            yj = p.y[:, :, j, None]
            below = yj < lo
            crossing |= (yj <= hi) & ~below                              # NaN: neither
            net += below * step[:, :, j]
        ok &= ~np.any((crossing | (net > 0)) & m, axis=1)
    return ok


def _finger_clear(p: LineProfile, widths: FloatArray, thickness: float) -> NDArray[np.bool_]:
    """(N,) both finger slabs ``|y| ∈ [w/2, w/2 + thickness]`` free of solid on every line."""
    return _slabs_clear(p, (np.asarray(widths, dtype=np.float64) / 2)[:, None], thickness)[:, 0]


def min_clear_width(p: LineProfile, candidates: FloatArray, thickness: float) -> FloatArray:
    """(N,) smallest candidate width whose fingers start clear and enclose a crossing; NaN if none.

    Clear: :func:`_slabs_clear` at ``h = w/2``; enclosed: some crossing has ``|y| < w/2``.
    """
    w = np.sort(np.asarray(candidates, dtype=np.float64))
    h = w / 2                                                            # (K,)
    nearest = np.where(p.mask, np.min(np.abs(p.y), axis=2, initial=np.inf, where=~np.isnan(p.y)),
                       np.inf).min(axis=1, initial=np.inf)                # (N,) nearest |y|
    ok = (nearest[:, None] < h) & _slabs_clear(p, h[None], thickness)     # (N, K)
    first = np.argmax(ok, axis=1)
    return np.where(ok.any(1), w[first], np.nan)


@dataclass
class ContactResult:
    valid: NDArray[np.bool_]   # (N,) fingers start clear and both find a facing contact
    mu_needed: FloatArray      # (N,) tan of the larger friction-cone angle (inf if invalid)
    p_plus: FloatArray         # (N, 3) contact points, grasp frame
    p_minus: FloatArray
    span: FloatArray           # (N,) contact separation along y


def _patch(p: LineProfile, widths: FloatArray, sign: float,
           touch_depth: float) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Contact point and normal of the finger at ``y = sign·width/2`` closing toward 0."""
    y, n = p.y * sign, p.n * sign                      # mirror: every finger closes toward −y
    h = widths[:, None, None] / 2
    cand = np.where((y < h) & p.mask[..., None], y, -np.inf)             # (N, L, H)
    k = cand.argmax(-1)                                                  # first crossing per line
    yl = np.take_along_axis(cand, k[..., None], -1)[..., 0]              # (N, L)
    nl = np.take_along_axis(n, k[..., None, None], 2)[:, :, 0]           # (N, L, 3)
    top = yl.max(-1)                                                     # (N,)
    found = np.isfinite(top)
    patch = np.isfinite(yl) & (yl >= top[:, None] - touch_depth)
    w = patch.astype(np.float64)
    cnt = np.maximum(w.sum(-1), 1.0)
    pt = np.stack([(p.xz[..., 0] * w).sum(-1), (np.where(patch, yl, 0.0)).sum(-1),
                   (p.xz[..., 1] * w).sum(-1)], -1) / cnt[:, None]
    nrm = np.where(patch[..., None], nl, 0.0).sum(1)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=-1, keepdims=True), 1e-12)
    facing = nrm[:, 1] > 0                                              # faces the finger
    pt[:, 1] *= sign
    nrm = nrm * sign
    return pt, nrm, found & facing


def contacts(p: LineProfile, widths: FloatArray, finger_thickness: float,
             touch_depth: float = TOUCH_DEPTH) -> ContactResult:
    """Contacts and the friction needed for force closure at ``widths`` (see module doc)."""
    w = np.asarray(widths, dtype=np.float64).reshape(-1)
    clear = _finger_clear(p, w, finger_thickness)
    pp, n_p, ok_p = _patch(p, w, +1.0, touch_depth)
    pm, n_m, ok_m = _patch(p, w, -1.0, touch_depth)
    # The pads push along the closing axis: cone test of each contact normal against ±y.
    cos = np.minimum(n_p[:, 1], -n_m[:, 1])
    valid = clear & ok_p & ok_m & (pp[:, 1] > pm[:, 1] + 1e-6)
    ang = np.arccos(np.clip(cos, -1.0, 1.0))
    with np.errstate(over="ignore", invalid="ignore"):
        mu = np.where(valid & (cos > 1e-9), np.tan(ang), np.inf)
    return ContactResult(valid=valid, mu_needed=mu, p_plus=pp, p_minus=pm, span=pp[:, 1] - pm[:, 1])


def force_closure_mu(mesh: PreparedMesh, R: FloatArray, t: FloatArray, widths: FloatArray,
                     depths: FloatArray, pad_length: float, finger_thickness: float) -> FloatArray:
    """(N,) friction needed for force closure of grasps on ``mesh`` (∞ if never)."""
    prof = line_profile(mesh, R, t, depths, pad_length)
    return contacts(prof, widths, finger_thickness).mu_needed


def mu_label(mu_needed: FloatArray, mus: FloatArray = LABEL_MUS) -> FloatArray:
    """Lowest μ of ``mus`` (ascending) at which the grasp is antipodal; NaN if none (A.2.2)."""
    m = np.asarray(mu_needed, dtype=np.float64)
    grid = np.asarray(mus, dtype=np.float64)
    k = np.searchsorted(grid, m - 1e-9, side="left")
    out = np.full(m.shape, np.nan)
    ok = k < len(grid)
    out[ok] = grid[k[ok]]
    return out
