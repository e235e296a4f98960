"""Solids of revolution: open vessels and sealed shells, with exact convex collision parts.

Meshes come from revolving a closed (r, z) polygon whose ends lie on the axis
(`trimesh.creation.revolve`), which is watertight by construction. Collision parts are
built from the same profile instead of running CoACD:

- a *vessel* (open top, walls of thickness t) gets a bottom disc plus, for each height band
  of the wall that is convex in (r, z) within `BAND_TOL`, N angular sectors; each sector is
  the hull of the band's wall points at the visual mesh's own section angles, so the outer
  surface matches the visual exactly and the inner surface is cut by chords
  (sagitta r (1 - cos(pi/N)) <= `CHORD_TOL`);
- a *sealed* shell (closed container with a cavity) collides as the solid it encloses, as
  a stack of full-revolution hulls, one per convex height band.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from simbench.world.families.profiles import offset_inward, radius_at

# 36 sections (10 degrees): a 70 mm rim is off a true circle by at most 0.13 mm, and a
# 40-point profile stays under ~3k triangles.
SECTIONS = 36
# Largest allowed non-convexity of one height band, metres: 1 mm is about the D435's
# depth RMS at 0.6 m (z^2 * 0.08 px / (f * b) with f ~ 615 px, b = 50 mm; docs/robot.md).
BAND_TOL = 1.0e-3
# Largest allowed intrusion of a sector's inner chord into the cavity, metres.
CHORD_TOL = 0.6e-3
_SECTOR_COUNTS = (6, 9, 12, 18, 36)  # divisors of SECTIONS, coarse to fine


def revolve_polygon(poly: np.ndarray, sections: int = SECTIONS) -> trimesh.Trimesh:
    """Watertight solid from a closed (r, z) polygon starting and ending on the axis."""
    mesh = trimesh.creation.revolve(np.asarray(poly, dtype=float), sections=sections)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def revolve_points(pts2d: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """3-D points of each (r, z) point swept to each angle (about +z, from +x)."""
    r, z = pts2d[:, 0][None, :], pts2d[:, 1][None, :]
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    return np.stack([r * c, r * s, np.broadcast_to(z, (len(angles), len(pts2d)))],
                    axis=-1).reshape(-1, 3)


def nonconvexity(pts2d: np.ndarray) -> float:
    """How far (metres) the deepest point lies inside the 2-D convex hull of the set."""
    try:
        eq = ConvexHull(pts2d).equations
    except QhullError:  # collinear or too few points: flat, treat as convex
        return 0.0
    signed = pts2d @ eq[:, :2].T + eq[:, 2]  # <= 0 inside each facet's half-plane
    return float(np.max(-np.max(signed, axis=1)))


def split_bands(z: np.ndarray, band_points: Callable[[int, int], np.ndarray],
                tol: float = BAND_TOL) -> list[tuple[int, int]]:
    """Greedy split of ring indices 0..len(z)-1 into bands (a, b) with convex point sets.

    band_points(a, b) returns the (r, z) points of rings a..b. Bands share boundary rings
    and always span a positive height.
    """
    last = len(z) - 1
    bands: list[tuple[int, int]] = []
    a = 0
    while a < last:
        b = a + 1
        while b < last and (z[b] - z[a] < 1e-6 or nonconvexity(band_points(a, b + 1)) <= tol):
            b += 1
        bands.append((a, b))
        a = b
    return bands


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    return trimesh.convex.convex_hull(points)


@dataclass(frozen=True)
class Vessel:
    """An open-top vessel: z-increasing outer profile from (r0, 0) to the rim (R, H).

    The wall has normal thickness `wall`; the solid floor is `bottom` thick; the rim is a
    half-round lip of diameter equal to the rim's wall thickness.
    """

    outer: np.ndarray
    wall: float
    bottom: float

    def rings(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Wall rings (z, r_outer, r_inner) from the floor's top surface up to the rim."""
        zo = self.outer[:, 1]
        z = np.concatenate([[self.bottom], zo[zo > self.bottom + 1e-6]])
        r_out = radius_at(self.outer, z)
        r_in = offset_inward(self.outer, z, self.wall)
        if np.any(r_in < 1e-3):
            raise ValueError("vessel wall thicker than its radius")
        return z, r_out, r_in

    def lip(self) -> np.ndarray:
        """Interior points of the half-round lip, from the outer to the inner rim edge."""
        z, r_out, r_in = self.rings()
        centre = np.array([(r_out[-1] + r_in[-1]) / 2, z[-1]])
        rad = (r_out[-1] - r_in[-1]) / 2
        ang = np.radians([45.0, 90.0, 135.0])
        return centre + rad * np.stack([np.cos(ang), np.sin(ang)], axis=1)

    def polygon(self) -> np.ndarray:
        z, _, r_in = self.rings()
        inner = np.stack([r_in, z], axis=1)[::-1]
        return np.concatenate([[[0.0, 0.0]], self.outer, self.lip(), inner,
                               [[0.0, self.bottom]]])

    def mesh(self, sections: int = SECTIONS) -> trimesh.Trimesh:
        return revolve_polygon(self.polygon(), sections)

    def parts(self, sections: int = SECTIONS) -> list[trimesh.Trimesh]:
        """Bottom disc + sectored wall bands (see the module docstring)."""
        z, r_out, r_in = self.rings()
        full = 2 * np.pi * np.arange(sections) / sections
        below = self.outer[self.outer[:, 1] < self.bottom - 1e-6]
        disc = np.concatenate([[[0.0, 0.0], [0.0, self.bottom]], below,
                               [[r_out[0], self.bottom]]])
        parts = [_hull(revolve_points(disc, full))]
        lip = self.lip()
        last = len(z) - 1

        def band_points(a: int, b: int) -> np.ndarray:
            pts = [np.stack([r_out[a:b + 1], z[a:b + 1]], 1),
                   np.stack([r_in[a:b + 1], z[a:b + 1]], 1)]
            if b == last:
                pts.append(lip)
            return np.concatenate(pts)

        for a, b in split_bands(z, band_points):
            n = sector_count(float(np.min(r_in[a:b + 1])), sections)
            step = sections // n
            pts2d = band_points(a, b)
            for j in range(n):
                ang = 2 * np.pi * (j * step + np.arange(step + 1)) / sections
                parts.append(_hull(revolve_points(pts2d, ang)))
        return parts


def sector_count(r_inner: float, sections: int = SECTIONS) -> int:
    """Fewest sectors whose inner chords stay within CHORD_TOL of a circle of r_inner."""
    for n in _SECTOR_COUNTS:
        if sections % n == 0 and r_inner * (1 - np.cos(np.pi / n)) <= CHORD_TOL:
            return n
    return sections


def sealed_mesh(outer_poly: np.ndarray, cavity_poly: np.ndarray,
                sections: int = SECTIONS) -> trimesh.Trimesh:
    """Closed shell: outer solid with the cavity solid removed (inward-facing normals).

    Both polygons are closed (r, z) outlines with their ends on the axis; the result has
    two watertight components and its signed volume is the wall volume.
    """
    outer = revolve_polygon(outer_poly, sections)
    cavity = revolve_polygon(cavity_poly, sections)
    cavity.invert()
    return trimesh.util.concatenate([outer, cavity])


def solid_parts(outer_poly: np.ndarray, sections: int = SECTIONS,
                tol: float = BAND_TOL) -> list[trimesh.Trimesh]:
    """Convex full-revolution hulls covering the solid enclosed by `outer_poly`."""
    outline = np.asarray(outer_poly, dtype=float)[1:-1]  # drop the two axis points
    z = outline[:, 1]

    def band_points(a: int, b: int) -> np.ndarray:
        axis = np.array([[0.0, z[a]], [0.0, z[b]]])
        return np.concatenate([outline[a:b + 1], axis])

    full = 2 * np.pi * np.arange(sections) / sections
    return [_hull(revolve_points(band_points(a, b), full))
            for a, b in split_bands(z, band_points, tol)]
