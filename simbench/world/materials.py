"""Object materials: appearance (for the renderer) and physics (density, friction).

A `Material` is one of three kinds, matching the benchmark's tracks:

- ``general``: opaque, diffuse, varied colour (plastic, cardboard, ceramic, wood, paint);
- ``glossy``: specular and reflective (glazed ceramic, polished aluminium, lacquered plastic);
- ``transparent``: glass or clear plastic with low alpha and a slight tint.

`sample_material(kind, rng, family)` draws a substance that is plausible for the object
family (a glass bowl, a cardboard box, an aluminium can, never a cardboard mug) and then
its colour and surface parameters.

Densities are typical handbook values for the bulk substance (e.g. CRC Handbook of
Chemistry and Physics, MatWeb): soda-lime glass 2.44-2.52 g/cm^3 (2500 used), PET
1.33-1.38 (1380, crystalline-ish bottle grade), PMMA 1.18-1.19, polystyrene 1.04-1.06,
polypropylene 0.90-0.91, HDPE 0.94-0.97, ABS 1.03-1.06, melamine-formaldehyde 1.48-1.50,
porcelain/stoneware 2.3-2.5, aluminium 2.70, solid paperboard 0.6-0.8, beech/pine wood
0.5-0.75. Objects are modelled as walls of these substances (see objects.py), so the mass
is the mass of an empty container.

Friction is MuJoCo's sliding coefficient. ``Material.friction`` is the object's own value,
used for object-table and object-object contacts (MuJoCo combines two geoms' friction with
the element-wise maximum). Ranges are dry-contact ballparks: glass 0.6-0.9, hard plastics
0.5-0.8, cardboard 0.7-1.0.

The gripper pads are a silicone-like elastomer, and what they grip with depends on what
they touch: :data:`PAD_FRICTION` gives the pad-object sliding coefficient per substance,
which the executor puts on the pads while they touch that object (the pads have contact
priority, so their value is the one MuJoCo uses). Sources and judgement, plainly: handbook
tables give dry, clean rubber on hard solids a static coefficient of 1 or more (CRC Handbook
of Chemistry and Physics, "rubber on solids 1-4"; GraspIt!'s material table, Miller & Allen
2004, uses 1.0 static / 0.9 kinetic for rubber on glass, metal, wood and plastic alike), and
thin films of dust or moisture lower rubber friction most on smooth, hard surfaces. MuJoCo
has one coefficient and a grasp slips in the sliding regime, so the values below are
kinetic, below the clean-surface handbook values, and ranked by surface: smooth, hard,
non-porous surfaces lowest (glass, glaze, polished metal, smooth clear plastics: 0.6-0.7;
waxy polyolefins PP/HDPE 0.6 for their low surface energy), rough or fibrous ones higher
(painted metal, ABS 0.8; unglazed ceramic, wood 0.9; cardboard 1.0). They are judgement
values within those ranges, not measurements of a 2F-85 pad, and closed-loop glass success
is sensitive to them (the README's comparison says by how much).
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

from simbench.api.materials import MATERIAL_KINDS

# MuJoCo's defaults for the two secondary friction coefficients (torsional in metres,
# rolling); condim=4 uses the torsional one, which lets a pinch grasp resist spinning.
TORSIONAL_FRICTION = 0.005
ROLLING_FRICTION = 0.0001


@dataclass(frozen=True)
class Material:
    """Appearance and physics of one object.

    rgba, specular, shininess and reflectance are MuJoCo material attributes (all in
    [0, 1]); density is kg/m^3 of the wall substance; friction is the sliding coefficient.
    """

    kind: str
    rgba: tuple[float, float, float, float]
    specular: float
    shininess: float
    reflectance: float
    density: float
    friction: float
    substance: str = ""

    def __post_init__(self) -> None:
        if self.kind not in MATERIAL_KINDS:
            raise ValueError(f"unknown material kind {self.kind!r}; use one of {MATERIAL_KINDS}")
        if self.density <= 0 or self.friction <= 0:
            raise ValueError("density and friction must be positive")

    @property
    def mj_friction(self) -> tuple[float, float, float]:
        """MuJoCo's (sliding, torsional, rolling) friction triple."""
        return (self.friction, TORSIONAL_FRICTION, ROLLING_FRICTION)

    @property
    def is_transparent(self) -> bool:
        return self.kind == "transparent"


@dataclass(frozen=True)
class Substance:
    """A bulk substance: density (kg/m^3) and sliding-friction range."""

    name: str
    density: float
    friction: tuple[float, float]


# Substances (densities and friction: see the module docstring).
# Pad-object sliding friction per substance (silicone-like pad; module docstring).
PAD_FRICTION: dict[str, float] = {
    "soda_lime_glass": 0.6, "pet": 0.65, "pmma": 0.65, "polystyrene": 0.65,
    "polypropylene": 0.6, "hdpe": 0.6, "abs": 0.8, "melamine": 0.7,
    "ceramic": 0.9, "glazed_ceramic": 0.6, "aluminium": 0.7, "painted_aluminium": 0.8,
    "cardboard": 1.0, "lacquered_cardboard": 0.7, "glossy_abs": 0.65, "wood": 0.9,
}
# A material without a known substance (e.g. a hand-made Material) grips like the smoothest
# surface of its kind.
_PAD_FRICTION_BY_KIND: dict[str, float] = {"general": 0.6, "glossy": 0.6, "transparent": 0.6}
GLASS = Substance("soda_lime_glass", 2500.0, (0.6, 0.8))
PET = Substance("pet", 1380.0, (0.6, 0.8))
PMMA = Substance("pmma", 1180.0, (0.6, 0.8))
POLYSTYRENE = Substance("polystyrene", 1050.0, (0.6, 0.8))
POLYPROPYLENE = Substance("polypropylene", 905.0, (0.6, 0.85))
HDPE = Substance("hdpe", 950.0, (0.6, 0.85))
ABS = Substance("abs", 1050.0, (0.6, 0.85))
MELAMINE = Substance("melamine", 1500.0, (0.6, 0.8))
CERAMIC = Substance("ceramic", 2400.0, (0.65, 0.9))
GLAZED_CERAMIC = Substance("glazed_ceramic", 2400.0, (0.6, 0.8))
ALUMINIUM = Substance("aluminium", 2700.0, (0.6, 0.8))
PAINTED_ALUMINIUM = Substance("painted_aluminium", 2700.0, (0.65, 0.85))
CARDBOARD = Substance("cardboard", 700.0, (0.75, 1.0))
LACQUERED_CARDBOARD = Substance("lacquered_cardboard", 750.0, (0.6, 0.8))
GLOSSY_PLASTIC = Substance("glossy_abs", 1050.0, (0.55, 0.75))
WOOD = Substance("wood", 650.0, (0.7, 0.95))

# Which substances each family may be made of, per kind. Chosen so that every family's
# heaviest draw stays under the ~0.5 kg payload objects.py enforces (no steel, which at
# 7.9 g/cm^3 with 2-5 mm walls would exceed it).
_BY_KIND: dict[str, dict[str, tuple[Substance, ...]]] = {
    "general": {
        "bottle": (HDPE, POLYPROPYLENE),
        "cup": (POLYPROPYLENE, ABS, CERAMIC),
        "glass": (POLYPROPYLENE, MELAMINE),
        "bowl": (CERAMIC, MELAMINE, POLYPROPYLENE),
        "jar": (CERAMIC, HDPE),
        "box": (CARDBOARD, ABS),
        "can": (PAINTED_ALUMINIUM,),
        "mug": (CERAMIC, MELAMINE),
        "irregular": (ABS, WOOD, CERAMIC),
        "default": (ABS, POLYPROPYLENE, CERAMIC, WOOD),
    },
    "glossy": {
        "bottle": (ALUMINIUM, GLAZED_CERAMIC, GLOSSY_PLASTIC),
        "cup": (ALUMINIUM, GLAZED_CERAMIC, GLOSSY_PLASTIC),
        "glass": (ALUMINIUM, GLOSSY_PLASTIC),
        "bowl": (GLAZED_CERAMIC, ALUMINIUM, GLOSSY_PLASTIC),
        "jar": (GLAZED_CERAMIC, GLOSSY_PLASTIC),
        "box": (LACQUERED_CARDBOARD, GLOSSY_PLASTIC),
        "can": (ALUMINIUM,),
        "mug": (GLAZED_CERAMIC, ALUMINIUM),
        "irregular": (GLAZED_CERAMIC, ALUMINIUM, GLOSSY_PLASTIC),
        "default": (GLAZED_CERAMIC, ALUMINIUM, GLOSSY_PLASTIC),
    },
    "transparent": {
        "bottle": (GLASS, PET),
        "cup": (PET, POLYSTYRENE, GLASS),
        "glass": (GLASS,),
        "bowl": (GLASS, PMMA),
        "jar": (GLASS, PET),
        "box": (PMMA, PET),
        "can": (PET,),
        "mug": (GLASS,),
        "irregular": (GLASS, PMMA),
        "default": (GLASS, PMMA, PET),
    },
}

_METALS = (ALUMINIUM, PAINTED_ALUMINIUM)


def pad_friction(material: Material) -> float:
    """Sliding friction between a gripper pad and an object of this material."""
    return PAD_FRICTION.get(material.substance, _PAD_FRICTION_BY_KIND[material.kind])


def substances_for(kind: str, family: str) -> tuple[Substance, ...]:
    """The substances `sample_material` may draw for this kind and family."""
    if kind not in _BY_KIND:
        raise ValueError(f"unknown material kind {kind!r}; use one of {MATERIAL_KINDS}")
    table = _BY_KIND[kind]
    return table.get(family, table["default"])


def _hsv(rng: np.random.Generator, h: tuple[float, float], s: tuple[float, float],
         v: tuple[float, float]) -> tuple[float, float, float]:
    rgb = colorsys.hsv_to_rgb(rng.uniform(*h) % 1.0, rng.uniform(*s), rng.uniform(*v))
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]))


def _general_colour(rng: np.random.Generator, sub: Substance) -> tuple[float, float, float]:
    if sub in (CARDBOARD, WOOD) and rng.random() < 0.6:
        return _hsv(rng, (0.06, 0.11), (0.35, 0.65), (0.45, 0.8))  # kraft brown / wood
    if sub is CERAMIC and rng.random() < 0.3:
        return _hsv(rng, (0.0, 1.0), (0.0, 0.08), (0.85, 0.97))  # white ware
    return _hsv(rng, (0.0, 1.0), (0.25, 0.85), (0.35, 0.9))


def sample_material(kind: str, rng: np.random.Generator, family: str = "default") -> Material:
    """Draw a material of `kind` plausible for `family` (see `substances_for`)."""
    options = substances_for(kind, family)
    sub = options[int(rng.integers(len(options)))]
    friction = float(rng.uniform(*sub.friction))
    if kind == "general":
        rgb = _general_colour(rng, sub)
        alpha = 1.0
        specular = float(rng.uniform(0.05, 0.3))
        shininess = float(rng.uniform(0.05, 0.3))
        reflectance = 0.0
    elif kind == "glossy":
        if sub in _METALS:  # bare or anodised metal: grey, faintly tinted
            rgb = _hsv(rng, (0.0, 1.0), (0.0, 0.25), (0.6, 0.9))
            reflectance = float(rng.uniform(0.3, 0.6))
        else:
            rgb = _hsv(rng, (0.0, 1.0), (0.2, 0.9), (0.4, 0.95))
            reflectance = float(rng.uniform(0.15, 0.4))
        alpha = 1.0
        specular = float(rng.uniform(0.7, 1.0))
        shininess = float(rng.uniform(0.7, 1.0))
    else:  # transparent: near-white with a slight tint (greenish soda-lime, bluish PET)
        rgb = _hsv(rng, (0.3, 0.65), (0.0, 0.15), (0.85, 1.0))
        alpha = float(rng.uniform(0.15, 0.35))
        specular = float(rng.uniform(0.8, 1.0))
        shininess = float(rng.uniform(0.85, 1.0))
        reflectance = float(rng.uniform(0.05, 0.2))
    return Material(
        kind=kind,
        rgba=(rgb[0], rgb[1], rgb[2], alpha),
        specular=specular,
        shininess=shininess,
        reflectance=reflectance,
        density=sub.density,
        friction=friction,
        substance=sub.name,
    )
