"""Closed containers of revolution: bottle (with cap), jar (with lid), can.

Each is a sealed shell: an outer surface and an inward-facing cavity surface, so the mass
is that of an empty container's walls. Collision is the enclosed solid (nothing can get
inside a closed container), as a few stacked convex hulls.

Ranges (mm):
- bottle: body diameter 45-70, height 140-200, neck radius 10-14, neck 15-30 long below a
  cap 12-20 tall and 1-2.5 wider than the neck, shoulder 1-1.6 x the radius drop, wall
  2-3.5 (glass bottles 2.5-4, the 2 mm floor is the wall-thickness spec's minimum);
- jar: body diameter 55-70, height 70-130, neck 2-6 narrower than the body, lid 10-18
  tall and never wider than the body, wall 2.5-4;
- can: diameter 52-68 (slim to standard beverage/food cans), height 80-160, chamfers
  3-6 at both ends, wall 2-2.5 (the modelling minimum, far thicker than real 0.1 mm foil).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import trimesh

from simbench.world.families.base import MM, Family, Params, uniform
from simbench.world.families.profiles import offset_inward, rounded_polyline
from simbench.world.families.revolution import sealed_mesh, solid_parts


def cavity_polygon(core: np.ndarray, wall: float) -> np.ndarray:
    """Closed (r, z) cavity outline `wall` inside a z-increasing outer profile `core`."""
    top = core[-1, 1] - wall
    zc = core[:, 1]
    z = np.concatenate([[wall], zc[(zc > wall + 1e-6) & (zc < top - 1e-6)], [top]])
    r = offset_inward(core, z, wall)
    if np.any(r < 1e-3):
        raise ValueError("container wall thicker than its radius")
    return np.concatenate([[[0.0, wall]], np.stack([r, z], axis=1), [[0.0, top]]])


def _necked(p: Params) -> tuple[np.ndarray, np.ndarray]:
    """Outer polygon and cavity outline of a body + shoulder + neck + cap/lid container."""
    r, nr, cr, h = p["radius"], p["neck_radius"], p["cap_radius"], p["height"]
    z_body, z_neck, z_cap = p["body_height"], p["body_height"] + p["shoulder"], h - p["cap_height"]
    fillets = [0, p["base_fillet"], p["shoulder_fillet"], p["neck_fillet"]]
    core = rounded_polyline([(0, 0), (r, 0), (r, z_body), (nr, z_neck), (nr, h)], fillets + [0])
    outer = rounded_polyline(
        [(0, 0), (r, 0), (r, z_body), (nr, z_neck), (nr, z_cap), (cr, z_cap), (cr, h), (0, h)],
        fillets + [0, 0.5 * MM, 1.5 * MM, 0])
    return outer, cavity_polygon(core[1:], p["wall"])


# --- bottle ------------------------------------------------------------------------

def sample_bottle(rng: np.random.Generator) -> Params:
    r = uniform(rng, 22.5, 35.0) * MM
    h = uniform(rng, 140.0, 200.0) * MM
    nr = uniform(rng, 10.0, 14.0) * MM
    cap_h = uniform(rng, 12.0, 20.0) * MM
    neck = uniform(rng, 15.0, 30.0) * MM
    shoulder = max(r - nr, 15.0 * MM) * uniform(rng, 1.0, 1.6)
    return {"radius": r, "height": h, "neck_radius": nr,
            "cap_radius": nr + uniform(rng, 1.0, 2.5) * MM, "cap_height": cap_h,
            "shoulder": shoulder, "body_height": h - cap_h - neck - shoulder,
            "base_fillet": uniform(rng, 3.0, 8.0) * MM,
            "shoulder_fillet": shoulder * uniform(rng, 0.6, 1.2),
            "neck_fillet": uniform(rng, 4.0, 8.0) * MM, "wall": uniform(rng, 2.0, 3.5) * MM}


# --- jar ---------------------------------------------------------------------------

def sample_jar(rng: np.random.Generator) -> Params:
    r = uniform(rng, 27.5, 35.0) * MM
    h = uniform(rng, 70.0, 130.0) * MM
    nr = r - uniform(rng, 2.0, 6.0) * MM
    lid_h = uniform(rng, 10.0, 18.0) * MM
    shoulder = uniform(rng, 5.0, 12.0) * MM
    return {"radius": r, "height": h, "neck_radius": nr,
            "cap_radius": min(nr + uniform(rng, 1.5, 3.0) * MM, r), "cap_height": lid_h,
            "shoulder": shoulder,
            "body_height": h - lid_h - shoulder - uniform(rng, 2.0, 6.0) * MM,
            "base_fillet": uniform(rng, 3.0, 8.0) * MM,
            "shoulder_fillet": uniform(rng, 3.0, 8.0) * MM,
            "neck_fillet": uniform(rng, 2.0, 4.0) * MM, "wall": uniform(rng, 2.5, 4.0) * MM}


# --- can ---------------------------------------------------------------------------

def sample_can(rng: np.random.Generator) -> Params:
    return {"radius": uniform(rng, 26.0, 34.0) * MM, "height": uniform(rng, 80.0, 160.0) * MM,
            "bottom_chamfer": uniform(rng, 3.0, 6.0) * MM,
            "top_chamfer": uniform(rng, 3.0, 6.0) * MM, "wall": uniform(rng, 2.0, 2.5) * MM}


def _can(p: Params) -> tuple[np.ndarray, np.ndarray]:
    r, h, cb, ct = p["radius"], p["height"], p["bottom_chamfer"], p["top_chamfer"]
    outer = rounded_polyline(
        [(0, 0), (r - cb, 0), (r, 1.3 * cb), (r, h - 1.3 * ct), (r - ct, h), (0, h)],
        [0, 1.5 * MM, 3 * MM, 3 * MM, 1.5 * MM, 0])
    return outer, cavity_polygon(outer[1:-1], p["wall"])


Polygons = Callable[[Params], tuple[np.ndarray, np.ndarray]]


def _sealed_family(name: str, sample: Callable[[np.random.Generator], Params],
                   polygons: Polygons) -> Family:
    def visual(p: Params) -> trimesh.Trimesh:
        return sealed_mesh(*polygons(p))

    def collision(p: Params) -> list[trimesh.Trimesh]:
        return solid_parts(polygons(p)[0])

    return Family(name, sample, visual, collision)


BOTTLE = _sealed_family("bottle", sample_bottle, _necked)
JAR = _sealed_family("jar", sample_jar, _necked)
CAN = _sealed_family("can", sample_can, _can)
