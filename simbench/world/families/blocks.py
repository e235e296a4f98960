"""Box (a closed carton/case) and irregular (a random convex polyhedron, rock- or toy-like).

Ranges (mm):
- box: two horizontal sides 35-70 (so whichever face it lands on, one horizontal side is
  <= 70 mm), height 50-180, wall 2-4; sealed shell, so it weighs what an empty carton or
  clear case would;
- irregular: convex hull of 20-48 points on an ellipsoid with semi-axes 22-35 (so every
  width is <= 70 mm), pushed inward by up to 20 % at random; solid; it rests on its most
  stable hull face, with the origin under its centre of mass.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from simbench.world.families.base import MM, Family, Params, uniform

# --- box ---------------------------------------------------------------------------


def sample_box(rng: np.random.Generator) -> Params:
    return {"size_x": uniform(rng, 35.0, 70.0) * MM, "size_y": uniform(rng, 35.0, 70.0) * MM,
            "size_z": uniform(rng, 50.0, 180.0) * MM, "wall": uniform(rng, 2.0, 4.0) * MM}


def _box_outer(p: Params) -> trimesh.Trimesh:
    ext = np.array([p["size_x"], p["size_y"], p["size_z"]])
    box = trimesh.creation.box(extents=ext)
    box.apply_translation([0.0, 0.0, ext[2] / 2])
    return box


def box_visual(p: Params) -> trimesh.Trimesh:
    outer = _box_outer(p)
    w = p["wall"]
    ext = np.array([p["size_x"], p["size_y"], p["size_z"]]) - 2 * w
    cavity = trimesh.creation.box(extents=ext)
    cavity.apply_translation([0.0, 0.0, w + ext[2] / 2])
    cavity.invert()
    return trimesh.util.concatenate([outer, cavity])


def box_collision(p: Params) -> list[trimesh.Trimesh]:
    return [_box_outer(p)]


# --- irregular ---------------------------------------------------------------------


def sample_irregular(rng: np.random.Generator) -> Params:
    # The point cloud is regenerated from `point_seed`, so the params fully determine the
    # shape (they key the collision cache).
    return {"semi_x": uniform(rng, 22.0, 35.0) * MM, "semi_y": uniform(rng, 22.0, 35.0) * MM,
            "semi_z": uniform(rng, 22.0, 35.0) * MM, "points": float(rng.integers(20, 49)),
            "point_seed": float(rng.integers(2**31))}


def _resting_transform(hull: trimesh.Trimesh) -> np.ndarray:
    """4x4 transform putting the hull on its most stable face, origin below its COM.

    A convex body rests on face F iff its centre of mass projects into F; the face whose
    projected COM is farthest from the face's edges tips least easily.
    """
    com = hull.center_mass
    tri = hull.triangles
    n = hull.face_normals
    proj = com - ((com - tri[:, 0]) * n).sum(1, keepdims=True) * n
    margin = np.full(len(tri), np.inf)
    for k in range(3):
        a, b = tri[:, k], tri[:, (k + 1) % 3]
        inward = np.cross(n, b - a)  # in-plane, points into the (CCW seen from out) face
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        margin = np.minimum(margin, ((proj - a) * inward).sum(1))
    best = int(np.argmax(margin))
    rot = np.eye(4)
    rot[:3, :3] = trimesh.geometry.align_vectors(n[best], [0.0, 0.0, -1.0])[:3, :3]
    c = rot[:3, :3] @ com
    z_min = (hull.vertices @ rot[:3, :3].T)[:, 2].min()
    rot[:3, 3] = [-c[0], -c[1], -z_min]
    return rot


def irregular_visual(p: Params) -> trimesh.Trimesh:
    rng = np.random.default_rng(int(p["point_seed"]))
    dirs = rng.normal(size=(int(p["points"]), 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pts = dirs * rng.uniform(0.8, 1.0, size=(len(dirs), 1))
    pts *= np.array([p["semi_x"], p["semi_y"], p["semi_z"]])
    pts = Rotation.random(random_state=rng).apply(pts)
    hull = trimesh.convex.convex_hull(pts)
    hull.apply_transform(_resting_transform(hull))
    return hull


def irregular_collision(p: Params) -> list[trimesh.Trimesh]:
    return [irregular_visual(p)]  # already convex: the exact collision shape


BOX = Family("box", sample_box, box_visual, box_collision)
IRREGULAR = Family("irregular", sample_irregular, irregular_visual, irregular_collision)
