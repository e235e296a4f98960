"""Graspable table-top objects: procedural assets and how they enter an MjSpec.

An `ObjectAsset` is everything the scene builder needs for one object, in the object
frame (origin at the centre of the bottom, z up, z = 0 the resting face):

- ``visual``: watertight trimesh (a procedural one has <= ~3k faces); for the mug it is the
  union of two closed bodies (cup + handle) because no mesh-boolean backend is installed;
- ``collision``: convex parts covering the visual (exact constructions, see
  simbench.world.families; CoACD for user meshes, see mesh_folder.py);
- ``mass`` = visual volume x material density (wall volume for hollow and sealed
  shapes), ``com`` and ``inertia`` (3x3, about the COM, object axes) from the same mesh.

Graspability by the 85 mm 2F-85 holds by construction (family ranges, see
families/base.py) and is re-checked here: a draw whose narrowest horizontal width exceeds
80 mm, whose height is outside 3-20 cm or whose mass is outside 20-500 g is redrawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np
import trimesh

from simbench.world.decomposition import cache_key, cached_parts
from simbench.world.families import FAMILY_SPECS, Params, revolution
from simbench.world.materials import Material, sample_material

FAMILIES: tuple[str, ...] = tuple(FAMILY_SPECS)

# Bump when any family's geometry code changes: it keys the collision-part cache.
GEOMETRY_VERSION = 2

# Acceptance limits for a drawn object (the 3-20 cm, 20-500 g; the width keeps
# 5 mm of the 85 mm stroke even for the widest object, a bowl taken across).
MAX_GRASP_WIDTH = 0.080
HEIGHT_RANGE = (0.03, 0.20)
MASS_RANGE = (0.02, 0.5)
_MAX_DRAWS = 50

# Family mix per track: the transparent track leans to glassware (glasses, cups, bottles,
# bowls, jars) like GA-Grasp's transparent scenes; the general track to household items.
TRACK_WEIGHTS: dict[str, dict[str, float]] = {
    "transparent": {"bottle": 2, "cup": 2, "glass": 3, "bowl": 1.5, "jar": 1.5, "box": 1,
                    "can": 0.5, "mug": 1, "irregular": 0.5},
    "general": {"bottle": 1.5, "cup": 1.5, "glass": 0.5, "bowl": 1, "jar": 1, "box": 2,
                "can": 1.5, "mug": 1.5, "irregular": 1.5},
}


@dataclass
class ObjectAsset:
    """One object's geometry, material and inertial properties (object frame)."""

    name: str
    family: str
    material: Material
    visual: trimesh.Trimesh
    collision: list[trimesh.Trimesh]
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)


def sample_family(rng: np.random.Generator, track: str = "all") -> str:
    """A family drawn with `track`'s weights ("general", "glossy" -> general mix,
    "transparent"; anything else, e.g. "all": uniform)."""
    weights = TRACK_WEIGHTS.get("general" if track == "glossy" else track)
    if weights is None:
        return FAMILIES[int(rng.integers(len(FAMILIES)))]
    w = np.array([weights[f] for f in FAMILIES], dtype=float)
    return FAMILIES[int(rng.choice(len(FAMILIES), p=w / w.sum()))]


def mass_properties(mesh: trimesh.Trimesh, density: float
                    ) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com, inertia about the com) of a closed mesh of uniform density."""
    props = trimesh.triangles.mass_properties(mesh.triangles, density=density)
    return float(props.mass), np.asarray(props.center_mass), np.asarray(props.inertia)


def min_horizontal_width(mesh: trimesh.Trimesh, step_deg: float = 2.0) -> float:
    """Narrowest extent of the mesh over horizontal directions (what a side grasp spans)."""
    ang = np.radians(np.arange(0.0, 180.0, step_deg))
    proj = mesh.vertices[:, :2] @ np.stack([np.cos(ang), np.sin(ang)])
    return float(np.min(proj.max(axis=0) - proj.min(axis=0)))


def _acceptable(visual: trimesh.Trimesh, mass: float) -> bool:
    height = float(visual.bounds[1, 2] - visual.bounds[0, 2])
    return (visual.is_watertight
            and HEIGHT_RANGE[0] <= height <= HEIGHT_RANGE[1]
            and MASS_RANGE[0] <= mass <= MASS_RANGE[1]
            and min_horizontal_width(visual) <= MAX_GRASP_WIDTH)


def make_object(family: str, material_kind: str, rng: np.random.Generator,
                name: str | None = None, use_cache: bool = True) -> ObjectAsset:
    """Draw one object of `family` with a `material_kind` material.

    Deterministic in `rng`. Collision parts are cached on disk keyed by (family, params,
    GEOMETRY_VERSION, revolution tolerances) unless use_cache is False.
    """
    if family not in FAMILY_SPECS:
        raise ValueError(f"unknown family {family!r}; use one of {FAMILIES}")
    spec = FAMILY_SPECS[family]
    material = sample_material(material_kind, rng, family)
    for _ in range(_MAX_DRAWS):
        params: Params = spec.sample(rng)
        visual = spec.visual(params)
        mass, com, inertia = mass_properties(visual, material.density)
        if _acceptable(visual, mass):
            break
    else:  # pragma: no cover - the family ranges are designed never to get here
        raise RuntimeError(f"no acceptable {family} in {_MAX_DRAWS} draws")
    key = cache_key("procedural", {
        "family": family, "params": params, "version": GEOMETRY_VERSION,
        "sections": revolution.SECTIONS, "band_tol": revolution.BAND_TOL,
        "chord_tol": revolution.CHORD_TOL})
    collision = cached_parts("collision", key, lambda: spec.collision(params), use_cache)
    return ObjectAsset(name=name or f"{family}_{material_kind}", family=family,
                       material=material, visual=visual, collision=collision, mass=mass,
                       com=com, inertia=inertia, params={**params, "grasp": spec.grasp})


def with_material(asset: ObjectAsset, material: Material,
                  max_mass: float = MASS_RANGE[1]) -> ObjectAsset:
    """`asset` made of `material`: mass = visual volume x density, capped at max_mass.

    Used for user meshes, whose solid volume x a wall substance's density can be far too
    heavy (a solid 1 l plastic bottle would weigh 1 kg). When capped, the returned
    material carries the lowered *effective* density, so mass == volume x density holds.
    """
    mass, com, inertia = mass_properties(asset.visual if asset.visual.is_watertight
                                         else asset.visual.convex_hull, material.density)
    if mass > max_mass:
        scale = max_mass / mass
        material = replace(material, density=material.density * scale)
        mass, inertia = max_mass, inertia * scale
    return replace(asset, material=material, mass=mass, com=com, inertia=inertia)


def _add_mesh(spec: mujoco.MjSpec, name: str, mesh: trimesh.Trimesh) -> None:
    spec.add_mesh(name=name, uservert=np.asarray(mesh.vertices, float).ravel().tolist(),
                  userface=np.asarray(mesh.faces, int).ravel().tolist())


def add_object_to_spec(spec: mujoco.MjSpec, asset: ObjectAsset, body_name: str,
                       pos: Any = (0.0, 0.0, 0.0), quat: Any = (1.0, 0.0, 0.0, 0.0)
                       ) -> mujoco.MjsBody:
    """Add `asset` as a free body of the world (geom groups: docs/ARCHITECTURE.md).

    The body carries an explicit inertial (mass, com, full inertia), one visual mesh geom
    (group 1, or 2 if transparent; contype = conaffinity = 0; the material) and one
    collision mesh geom per convex part (group 3; material friction, condim 4 for
    torsional friction, margin 0). Names are prefixed with body_name. MuJoCo re-centres
    each mesh on its own inertial frame at compile time and moves the geom to match, so
    the geoms end up exactly where the asset's vertices say.
    """
    m = asset.material
    body = spec.worldbody.add_body(name=body_name, pos=list(pos), quat=list(quat))
    body.add_freejoint(name=f"{body_name}_joint")
    body.explicitinertial = True
    body.mass = asset.mass
    body.ipos = np.asarray(asset.com, float).tolist()
    i = np.asarray(asset.inertia, float)
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]

    spec.add_material(name=f"{body_name}_material", rgba=list(m.rgba), specular=m.specular,
                      shininess=m.shininess, reflectance=m.reflectance)
    _add_mesh(spec, f"{body_name}_visual", asset.visual)
    body.add_geom(name=f"{body_name}_visual", type=mujoco.mjtGeom.mjGEOM_MESH,
                  meshname=f"{body_name}_visual", material=f"{body_name}_material",
                  group=2 if m.is_transparent else 1, contype=0, conaffinity=0)
    for k, part in enumerate(asset.collision):
        name = f"{body_name}_collision{k}"
        _add_mesh(spec, name, part)
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, group=3,
                      friction=list(m.mj_friction), condim=4, margin=0.0,
                      rgba=[0.5, 0.5, 0.5, 0.3])
    return body
