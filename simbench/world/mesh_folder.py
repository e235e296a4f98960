"""User meshes (OBJ/STL, e.g. YCB or GraspNet models) as `ObjectAsset`s.

Each file in the folder becomes one object:

- units: metres expected; a mesh larger than 1 m in any direction is taken to be in
  millimetres and scaled by 0.001 (no table-top object is a metre long), unless `scale`
  is given;
- frame: the mesh keeps its orientation (z up assumed) and is moved so the origin is at
  the centre of its bounding box's bottom face (z = 0 is where it rests);
- repair: duplicate vertices merged, degenerate faces dropped, small holes filled,
  normals made consistent. If it is still not watertight it is kept for rendering, but its
  convex hull gives the mass properties (a warning says so);
- mass: volume x material density, capped at 0.5 kg by lowering the effective density
  (`objects.with_material`): scanned objects are closed surfaces of mostly hollow things;
- collision: CoACD parts, cached on disk (`decomposition.convex_decompose`).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from simbench.world.decomposition import convex_decompose
from simbench.world.materials import sample_material
from simbench.world.objects import (
    MAX_GRASP_WIDTH,
    ObjectAsset,
    min_horizontal_width,
    with_material,
)

MESH_SUFFIXES = (".obj", ".stl")
MILLIMETRE_THRESHOLD = 1.0  # metres; see the module docstring
USER_FAMILY = "mesh"


def _repair(mesh: trimesh.Trimesh) -> bool:
    """Clean `mesh` in place; return whether it is watertight afterwards."""
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh)
    return bool(mesh.is_watertight)


def load_mesh(file: str | Path, material_kind: str = "general",
              rng: np.random.Generator | None = None, scale: float | None = None,
              **coacd_kwargs: Any) -> ObjectAsset:
    """One mesh file as an asset (see the module docstring for the conventions)."""
    file = Path(file)
    rng = rng if rng is not None else np.random.default_rng(0)
    mesh = trimesh.load(file, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"{file}: no triangles")
    if scale is None:
        scale = 0.001 if float(np.max(mesh.extents)) > MILLIMETRE_THRESHOLD else 1.0
    mesh.apply_scale(scale)
    lo, hi = mesh.bounds
    mesh.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    watertight = _repair(mesh)
    if not watertight:
        warnings.warn(f"{file.name}: not watertight after repair; using its convex hull "
                      "for mass and inertia", stacklevel=2)
    if min_horizontal_width(mesh) > MAX_GRASP_WIDTH:
        warnings.warn(f"{file.name}: narrowest horizontal width "
                      f"{min_horizontal_width(mesh) * 1000:.0f} mm; it may not fit the "
                      "85 mm gripper", stacklevel=2)
    collision = convex_decompose(mesh, **coacd_kwargs)
    template = ObjectAsset(
        name=file.stem, family=USER_FAMILY,
        material=sample_material(material_kind, rng, USER_FAMILY), visual=mesh,
        collision=collision, mass=0.0, com=np.zeros(3), inertia=np.zeros((3, 3)),
        params={"file": str(file), "scale": scale, "watertight": watertight})
    return with_material(template, template.material)


def load_mesh_folder(path: str | Path, material_kind: str = "general",
                     rng: np.random.Generator | None = None, scale: float | None = None,
                     **coacd_kwargs: Any) -> list[ObjectAsset]:
    """Every .obj/.stl file directly in `path` (sorted by name) as an asset."""
    folder = Path(path).expanduser()
    if not folder.is_dir():
        raise FileNotFoundError(f"mesh folder {folder} does not exist")
    rng = rng if rng is not None else np.random.default_rng(0)
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_SUFFIXES)
    return [load_mesh(f, material_kind, rng, scale, **coacd_kwargs) for f in files]
