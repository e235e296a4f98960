"""Mug: a straight-walled ceramic-style vessel with a D-shaped handle on +x.

Ranges (mm): body diameter 60-70, height 75-105, wall 3-5, floor 4-7 (typical 300 ml
mugs); handle attached at 18-30 % and 72-85 % of the height, reaching 18-28 mm out, with
an elliptical section 6-9 mm thick radially and 10-14 mm wide (room for a finger).

No mesh-boolean backend is installed, so the handle is its own watertight tube whose
flat end caps sit inside the wall (at mid-wall radius), and the visual mesh is the
concatenation of the two closed bodies. The overlap of each end with the wall is counted
twice in the mass: about pi * 7 mm * 4.5 mm * 2.5 mm ~ 0.25 cm^3 per end, well under 1 %
of a mug's wall volume.
"""

from __future__ import annotations

import itertools

import numpy as np
import trimesh

from simbench.world.families.base import MM, Family, Params, uniform
from simbench.world.families.profiles import rounded_polyline
from simbench.world.families.revolution import Vessel

_RINGS = 13  # handle centreline samples: 15 degree steps along the half-ellipse
_RING_POINTS = 12  # points around the handle's cross-section
_HANDLE_PIECES = 6  # convex pieces along the handle (each spans 30 degrees of arc)


def sample_mug(rng: np.random.Generator) -> Params:
    height = uniform(rng, 75.0, 105.0) * MM
    bottom = uniform(rng, 4.0, 7.0) * MM
    return {"radius": uniform(rng, 30.0, 35.0) * MM, "height": height,
            "wall": uniform(rng, 3.0, 5.0) * MM, "bottom": bottom,
            "corner_radius": uniform(rng, 0.4, 0.9) * bottom,
            "handle_low": height * uniform(rng, 0.18, 0.3),
            "handle_high": height * uniform(rng, 0.72, 0.85),
            "handle_reach": uniform(rng, 18.0, 28.0) * MM,
            "handle_thick": uniform(rng, 3.0, 4.5) * MM,  # radial half-thickness
            "handle_width": uniform(rng, 5.0, 7.0) * MM}  # half-width along y


def mug_body(p: Params) -> Vessel:
    r, h = p["radius"], p["height"]
    outer = rounded_polyline([(0, 0), (r, 0), (r, h)], [0, p["corner_radius"], 0])
    return Vessel(outer[1:], p["wall"], p["bottom"])


def handle_rings(p: Params) -> tuple[np.ndarray, np.ndarray]:
    """Cross-section rings (RINGS, RING_POINTS, 3) and centreline points (RINGS, 3).

    The centreline is a half-ellipse in the xz plane from the upper to the lower
    attachment, leaving and entering the wall radially at mid-wall radius.
    """
    x0 = p["radius"] - p["wall"] / 2
    z_mid = (p["handle_high"] + p["handle_low"]) / 2
    half_h = (p["handle_high"] - p["handle_low"]) / 2
    reach = p["handle_reach"] + p["wall"] / 2
    phi = np.linspace(0.0, np.pi, _RINGS)
    centre = np.stack([x0 + reach * np.sin(phi), np.zeros_like(phi),
                       z_mid + half_h * np.cos(phi)], axis=1)
    tangent = np.stack([reach * np.cos(phi), np.zeros_like(phi), -half_h * np.sin(phi)], 1)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.stack([-tangent[:, 2], np.zeros_like(phi), tangent[:, 0]], axis=1)  # T x y
    psi = 2 * np.pi * np.arange(_RING_POINTS) / _RING_POINTS
    y = np.array([0.0, 1.0, 0.0])
    rings = (centre[:, None, :]
             + p["handle_thick"] * np.cos(psi)[None, :, None] * normal[:, None, :]
             + p["handle_width"] * np.sin(psi)[None, :, None] * y[None, None, :])
    return rings, centre


def handle_mesh(p: Params) -> trimesh.Trimesh:
    """Watertight tube along the handle centreline with flat end caps."""
    rings, centre = handle_rings(p)
    n, m = rings.shape[:2]
    verts = np.concatenate([rings.reshape(-1, 3), centre[[0, -1]]])
    idx = np.arange(n * m).reshape(n, m)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = np.roll(idx[1:], -1, axis=1), idx[1:]
    sides = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)])
    k = np.arange(m)
    cap0 = np.stack([np.full(m, n * m), (k + 1) % m, k], axis=1)
    cap1 = np.stack([np.full(m, n * m + 1), idx[-1][k], idx[-1][(k + 1) % m]], axis=1)
    mesh = trimesh.Trimesh(verts, np.concatenate([sides, cap0, cap1]), process=False)
    mesh.fix_normals()  # consistent outward winding whatever the ring orientation
    return mesh


def handle_parts(p: Params) -> list[trimesh.Trimesh]:
    """Hulls of consecutive ring groups (30 degree arcs: the inner side fills by < 1 mm)."""
    rings, _ = handle_rings(p)
    cuts = np.linspace(0, len(rings) - 1, _HANDLE_PIECES + 1).round().astype(int)
    return [trimesh.convex.convex_hull(rings[lo:hi + 1].reshape(-1, 3))
            for lo, hi in itertools.pairwise(cuts)]


def mug_visual(p: Params) -> trimesh.Trimesh:
    return trimesh.util.concatenate([mug_body(p).mesh(), handle_mesh(p)])


def mug_collision(p: Params) -> list[trimesh.Trimesh]:
    return mug_body(p).parts() + handle_parts(p)


MUG = Family("mug", sample_mug, mug_visual, mug_collision)
