"""2-D profile curves (r, z) for solids of revolution: corners, fillets, Bezier arcs.

A profile is an (n, 2) float array of (radius, height) points in metres, ordered from the
bottom up. Families describe their outline as a few corner points with fillet radii;
`rounded_polyline` turns that into a smooth polyline with few points (each point costs
2 x sections triangles once revolved, so point counts are kept small on purpose).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# Angular step of fillet arcs: 20 degrees keeps curved rims/shoulders smooth under the
# renderer's normal interpolation while keeping profiles short.
ARC_STEP = np.radians(20.0)


def fillet(a: np.ndarray, b: np.ndarray, c: np.ndarray, radius: float) -> np.ndarray:
    """Arc points replacing corner `b` of the path a -> b -> c by a circle of `radius`.

    The tangent length is clamped to 45 % of the shorter leg so neighbouring fillets
    never overlap (the effective radius shrinks instead).
    """
    u = (a - b) / np.linalg.norm(a - b)
    v = (c - b) / np.linalg.norm(c - b)
    cos_full = float(np.clip(u @ v, -1.0, 1.0))
    half = 0.5 * np.arccos(cos_full)
    if radius <= 0 or half > np.radians(89.5):  # straight enough: keep the corner
        return b[None, :]
    dist = radius / np.tan(half)
    dist_max = 0.45 * min(np.linalg.norm(a - b), np.linalg.norm(c - b))
    if dist > dist_max:
        dist = dist_max
        radius = dist * np.tan(half)
    t1, t2 = b + u * dist, b + v * dist
    bis = (u + v) / np.linalg.norm(u + v)
    centre = b + bis * (radius / np.sin(half))
    a1 = np.arctan2(*(t1 - centre)[::-1])
    a2 = np.arctan2(*(t2 - centre)[::-1])
    sweep = (a2 - a1 + np.pi) % (2 * np.pi) - np.pi  # shortest way round
    # Fillets under 2 mm (cap and lid edges) only soften a silhouette: 45 degree steps.
    step = ARC_STEP if radius >= 2e-3 else np.radians(45.0)
    n = max(2, int(np.ceil(abs(sweep) / step - 1e-9)) + 1)
    ang = a1 + sweep * np.linspace(0.0, 1.0, n)
    return centre + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def rounded_polyline(corners: Sequence[Sequence[float]],
                     radii: Sequence[float]) -> np.ndarray:
    """Polyline through `corners` with interior corner i rounded by `radii[i]`.

    radii has one entry per corner; the first and last are ignored (end points stay).
    """
    pts = np.asarray(corners, dtype=float)
    out = [pts[0][None, :]]
    for i in range(1, len(pts) - 1):
        out.append(fillet(pts[i - 1], pts[i], pts[i + 1], float(radii[i])))
    out.append(pts[-1][None, :])
    return _dedupe(np.concatenate(out, axis=0))


def bezier(p0: Sequence[float], p1: Sequence[float], p2: Sequence[float],
           n: int) -> np.ndarray:
    """n points of the quadratic Bezier curve p0 -> (control p1) -> p2."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    a, b, c = (np.asarray(p, dtype=float) for p in (p0, p1, p2))
    return (1 - t) ** 2 * a + 2 * (1 - t) * t * b + t**2 * c


def _dedupe(pts: np.ndarray, eps: float = 1e-7) -> np.ndarray:
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > eps
    return pts[keep]


def radius_at(profile: np.ndarray, z: np.ndarray | float) -> np.ndarray:
    """Radius of a z-monotone profile at height(s) z (linear interpolation)."""
    return np.interp(z, profile[:, 1], profile[:, 0])


def offset_inward(profile: np.ndarray, z: np.ndarray, thickness: float) -> np.ndarray:
    """Radii of the surface `thickness` inside a z-monotone outer profile, at heights z.

    A horizontal offset of t / cos(slope) gives a wall of normal thickness t where the wall
    is locally straight; the factor is capped at 2 so near-horizontal stretches (bottom
    corners) do not eat the whole radius.
    """
    zs, rs = profile[:, 1], profile[:, 0]
    if np.any(np.diff(zs) <= 0):
        raise ValueError("offset_inward needs a strictly z-increasing profile")
    slope = np.gradient(rs, zs)  # dr/dz at the vertices, averaged across corners
    factor = np.minimum(np.sqrt(1.0 + np.interp(z, zs, slope) ** 2), 2.0)
    return radius_at(profile, z) - thickness * factor
