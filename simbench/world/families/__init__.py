"""Procedural object families (shape only; materials and mass live in objects.py).

Each module builds one kind of geometry: `vessels` (open cup/glass/bowl), `mug` (vessel
plus handle), `sealed` (bottle/jar/can shells), `blocks` (box, irregular polyhedron), on
top of `profiles` (2-D outlines) and `revolution` (revolved meshes and exact convex parts).
"""

from __future__ import annotations

from simbench.world.families.base import SIDE_GRASP_MAX_WIDTH, Family, Params
from simbench.world.families.blocks import BOX, IRREGULAR
from simbench.world.families.mug import MUG
from simbench.world.families.sealed import BOTTLE, CAN, JAR
from simbench.world.families.vessels import BOWL, CUP, GLASS

FAMILY_SPECS: dict[str, Family] = {
    f.name: f for f in (BOTTLE, CUP, GLASS, BOWL, JAR, BOX, CAN, MUG, IRREGULAR)
}

__all__ = ["FAMILY_SPECS", "SIDE_GRASP_MAX_WIDTH", "Family", "Params"]
