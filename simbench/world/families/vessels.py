"""Open-top vessels: cup, glass (tumbler or stemless wine glass), bowl.

Dimension ranges (millimetres) are typical of tableware and disposable cups and are
capped so an 85 mm 2F-85 can always take them:

- cup: rim diameter 55-70, base 65-90 % of the rim, height 70-110, wall 2-3.5,
  floor 3-5 (a tapered drinking cup);
- glass: tumbler (rim 55-70, base 80-100 % of the rim, height 80-130, floor 6-10: glass
  tumblers have thick bases) or stemless wine glass (belly 60-70 at 30-45 % of the height,
  rim 72-88 % and base 55-70 % of the belly, height 90-130); wall 2-3.5;
- bowl: rim diameter 65-80, height 30-50, foot 45-65 % of the rim, wall 3-5, floor 4-6
  (a small dessert/sauce bowl: wider bowls could not be closed on across, and their rim
  is the only grasp, see objects.py).
"""

from __future__ import annotations

import numpy as np

from simbench.world.families.base import MM, Family, Params, uniform
from simbench.world.families.profiles import bezier, rounded_polyline
from simbench.world.families.revolution import Vessel


def _straight_vessel(rim_r: float, base_r: float, height: float, corner: float,
                     wall: float, bottom: float) -> Vessel:
    """Straight (possibly tapered) wall with a rounded bottom corner."""
    outer = rounded_polyline([(0, 0), (base_r, 0), (rim_r, height)], [0, corner, 0])
    return Vessel(outer[1:], wall, bottom)  # outer profile starts off the axis


# --- cup ---------------------------------------------------------------------------

def sample_cup(rng: np.random.Generator) -> Params:
    rim = uniform(rng, 27.5, 35.0) * MM
    bottom = uniform(rng, 3.0, 5.0) * MM
    return {
        "rim_radius": rim,
        "base_radius": rim * uniform(rng, 0.65, 0.9),
        "height": uniform(rng, 70.0, 110.0) * MM,
        "wall": uniform(rng, 2.0, 3.5) * MM,
        "bottom": bottom,
        "corner_radius": uniform(rng, 0.4, 0.9) * bottom,
    }


def cup_vessel(p: Params) -> Vessel:
    return _straight_vessel(p["rim_radius"], p["base_radius"], p["height"],
                            p["corner_radius"], p["wall"], p["bottom"])


# --- glass -------------------------------------------------------------------------

def sample_glass(rng: np.random.Generator) -> Params:
    wall = uniform(rng, 2.0, 3.5) * MM
    if rng.random() < 0.5:  # tumbler
        rim = uniform(rng, 27.5, 35.0) * MM
        return {"style": 0.0, "rim_radius": rim, "base_radius": rim * uniform(rng, 0.8, 1.0),
                "height": uniform(rng, 80.0, 130.0) * MM, "wall": wall,
                "bottom": uniform(rng, 6.0, 10.0) * MM,
                "corner_radius": uniform(rng, 2.0, 5.0) * MM}
    belly = uniform(rng, 30.0, 35.0) * MM
    height = uniform(rng, 90.0, 130.0) * MM
    return {"style": 1.0, "belly_radius": belly, "belly_height": height * uniform(rng, 0.3, 0.45),
            "rim_radius": belly * uniform(rng, 0.72, 0.88),
            "base_radius": belly * uniform(rng, 0.55, 0.7), "height": height, "wall": wall,
            "bottom": uniform(rng, 5.0, 8.0) * MM, "corner_radius": uniform(rng, 2.0, 4.0) * MM}


def glass_vessel(p: Params) -> Vessel:
    if p["style"] == 0.0:
        return _straight_vessel(p["rim_radius"], p["base_radius"], p["height"],
                                p["corner_radius"], p["wall"], p["bottom"])
    corners = [(0, 0), (p["base_radius"], 0), (p["belly_radius"], p["belly_height"]),
               (p["rim_radius"], p["height"])]
    # A large belly fillet (clamped by `fillet`) turns the two cones into a smooth bulb.
    outer = rounded_polyline(corners, [0, p["corner_radius"], 0.8 * p["height"], 0])
    return Vessel(outer[1:], p["wall"], p["bottom"])


# --- bowl --------------------------------------------------------------------------

def sample_bowl(rng: np.random.Generator) -> Params:
    rim = uniform(rng, 32.5, 40.0) * MM
    height = uniform(rng, 30.0, 50.0) * MM
    return {"rim_radius": rim, "height": height, "foot_radius": rim * uniform(rng, 0.45, 0.65),
            "ctrl_r": rim * uniform(rng, 0.9, 1.0), "ctrl_z": height * uniform(rng, 0.2, 0.45),
            "wall": uniform(rng, 3.0, 5.0) * MM, "bottom": uniform(rng, 4.0, 6.0) * MM}


def bowl_vessel(p: Params) -> Vessel:
    # Quadratic Bezier from the foot to the rim: flares out fast, then rises (a bowl).
    outer = bezier((p["foot_radius"], 0.0), (p["ctrl_r"], p["ctrl_z"]),
                   (p["rim_radius"], p["height"]), 8)
    return Vessel(outer, p["wall"], p["bottom"])


CUP = Family("cup", sample_cup, lambda p: cup_vessel(p).mesh(), lambda p: cup_vessel(p).parts())
GLASS = Family("glass", sample_glass, lambda p: glass_vessel(p).mesh(),
               lambda p: glass_vessel(p).parts())
BOWL = Family("bowl", sample_bowl, lambda p: bowl_vessel(p).mesh(),
              lambda p: bowl_vessel(p).parts(), grasp="rim")
