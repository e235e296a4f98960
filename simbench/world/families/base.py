"""The `Family` record every procedural object family provides."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

# Shape parameters: metres (and integer seeds stored as floats), JSON-serialisable so
# they can key the collision cache and be logged with the scene.
Params = dict[str, float]

# Widest an object may be across its narrowest horizontal direction: 70 mm leaves 15 mm
# of the 2F-85's 85 mm stroke for approach error (docs/robot.md).
SIDE_GRASP_MAX_WIDTH = 0.070


@dataclass(frozen=True)
class Family:
    """A procedural object family.

    sample draws shape parameters; visual builds the watertight mesh in the object frame
    (origin at the bottom centre, z up); collision builds convex parts covering it.
    grasp says how an 85 mm gripper takes it: "side" (narrowest width <= 70 mm) or
    "rim" (a 3-5 mm wall pinched from above; the whole object is also <= 80 mm wide).
    """

    name: str
    sample: Callable[[np.random.Generator], Params]
    visual: Callable[[Params], trimesh.Trimesh]
    collision: Callable[[Params], list[trimesh.Trimesh]]
    grasp: str = "side"


def uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A float drawn from [lo, hi] (plain Python float, for JSON)."""
    return float(rng.uniform(lo, hi))


MM = 1e-3  # ranges below are written in millimetres for readability
