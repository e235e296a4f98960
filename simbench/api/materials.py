"""The material kinds every layer names: suite files, the depth-noise models, the world's
optical and friction properties, and the ``material`` column of the attempt records.

- ``general``: opaque, diffuse (the sensor measures it well);
- ``glossy``: opaque, specular (highlights drop or bias depth);
- ``transparent``: glass-like (depth passes through or is lost).
"""

from __future__ import annotations

__all__ = ["MATERIAL_KINDS"]

MATERIAL_KINDS: tuple[str, ...] = ("general", "glossy", "transparent")
