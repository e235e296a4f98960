"""What labels and the AP evaluation share: the gripper model, scene samples, checks.

The dataset's labels and ``simbench eval-ap`` judge a grasp with the *same* functions on the
*same* geometry, so a ground-truth label always passes its own evaluation:

- the **AP gripper** (:data:`AP_GEOMETRY`): GraspNet-1Billion's evaluation gripper (Fang et al.
  2020; docs/evaluation.md) in :mod:`simbench.geometry.gripper` boxes: fingers 10 mm thick
  (along the closing axis y), 20 mm high (z, the GraspNet grasp height) and 60 mm long behind the
  fingertips, at exactly ``±width/2`` (no pre-shape clearance), a 20 mm bottom plate
  behind them spanning the 85 mm stroke plus both fingers; no camera, no approach sweep;
  pads (the closing region) 35 mm long (the 2F-85's) × 20 mm;
- **scene samples**: every object's visual mesh sampled every ~3 mm
  (``SAMPLE_SPACING``, deterministic per object), moved by its pose; plus the table plane;
- **collision**: a scene sample inside a finger or the bottom plate, or a box corner below
  ``table + 3 mm`` (:func:`simbench.geometry.gripper.collision_free`);
- **empty**: no scene sample in the closing region (``points_between_fingers``);
- **force closure**: :mod:`simbench.dataset.force_closure` on the mesh of the object whose
  sample is nearest the grasp centre.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.dataset.raycast import PreparedMesh, prepare_mesh
from simbench.geometry.gripper import (
    GripperGeometry,
    collision_free,
    points_between_fingers,
)

__all__ = ["AP_GEOMETRY", "LABEL_DEPTHS", "LABEL_WIDTHS", "SAMPLE_SPACING", "SceneGeometry",
           "mesh_key", "object_samples", "transform"]

FloatArray = NDArray[np.float64]

AP_GEOMETRY = GripperGeometry(
    max_opening=0.085, pad_length=0.035, pad_width=0.020, finger_thickness=0.010,
    finger_width=0.020, finger_length=0.060, palm_length=0.020, palm_width=0.105,
    palm_thickness=0.020, include_camera=False, clearance=0.0)
LABEL_DEPTHS = np.array([0.01, 0.02, 0.03, 0.04])           # GraspNet's D
LABEL_WIDTHS = np.array([0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.085])  # width search (m)
SAMPLE_SPACING = 0.003
TABLE_MARGIN = 0.0   # collision_free adds its own 3 mm


def mesh_key(vertices: FloatArray, faces: NDArray[np.integer], extra: str = "") -> str:
    """Content hash of a mesh (object frame) plus parameters: the label cache key."""
    h = hashlib.sha1()
    h.update(np.ascontiguousarray(np.round(np.asarray(vertices, dtype=np.float64), 7)).tobytes())
    h.update(np.ascontiguousarray(np.asarray(faces, dtype=np.int64)).tobytes())
    h.update(extra.encode())
    return h.hexdigest()[:20]


def object_samples(mesh: PreparedMesh, spacing: float = SAMPLE_SPACING) -> tuple[FloatArray, FloatArray]:
    """Deterministic area-weighted surface samples (~1 per ``spacing²``) and their normals."""
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    n = int(np.clip(area.sum() / spacing**2, 200, 60000))
    seed = int(mesh_key(v, f)[:8], 16)
    rng = np.random.default_rng(seed)
    face = rng.choice(len(f), size=n, p=area / area.sum())
    r = rng.random((n, 2))
    fold = r.sum(1) > 1
    r[fold] = 1 - r[fold]
    pts = a[face] + r[:, :1] * (b - a)[face] + r[:, 1:] * (c - a)[face]
    return pts, mesh.normals[face]


def transform(T: FloatArray, pts: FloatArray) -> FloatArray:
    return np.asarray(pts) @ T[:3, :3].T + T[:3, 3]


@dataclass
class SceneGeometry:
    """A laid-out scene for grasp checks: meshes, poses, samples (world), table height."""

    meshes: list[PreparedMesh]      # object frame
    poses: FloatArray               # (N, 4, 4) world_T_object
    object_ids: NDArray[np.int64]   # (N,) scene object index of each entry
    table_height: float
    samples: FloatArray             # (S, 3) world
    owner: NDArray[np.int64]        # (S,) entry index of each sample
    tree: cKDTree

    @classmethod
    def build(cls, meshes: list[tuple[FloatArray, NDArray[np.integer]]] | list[PreparedMesh],
              poses: FloatArray, object_ids: NDArray[np.integer], table_height: float
              ) -> SceneGeometry:
        prepared = [m if isinstance(m, PreparedMesh) else prepare_mesh(*m) for m in meshes]
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        pts, owner = [], []
        for i, m in enumerate(prepared):
            s, _ = object_samples(m)
            pts.append(transform(poses[i], s))
            owner.append(np.full(len(s), i))
        samples = np.concatenate(pts) if pts else np.zeros((0, 3))
        own = np.concatenate(owner) if owner else np.zeros(0, dtype=np.int64)
        return cls(prepared, poses, np.asarray(object_ids, dtype=np.int64), float(table_height),
                   samples, own.astype(np.int64), cKDTree(samples if len(samples) else np.zeros((1, 3))))

    def collision_free(self, poses: FloatArray, widths: FloatArray, depths: FloatArray) -> NDArray[np.bool_]:
        """(N,) no scene sample in the AP gripper and no box corner under the table."""
        return collision_free(self.samples, poses, widths, depths, self.table_height + TABLE_MARGIN,
                              sweep=0.0, geometry=AP_GEOMETRY, tree=self.tree)

    def non_empty(self, poses: FloatArray, widths: FloatArray, depths: FloatArray) -> NDArray[np.bool_]:
        """(N,) at least one scene sample between the pads."""
        return points_between_fingers(self.samples, poses, widths, depths, geometry=AP_GEOMETRY,
                                      tree=self.tree) > 0

    def nearest_object(self, points: FloatArray) -> NDArray[np.int64]:
        """(N,) entry index of the object whose sample is nearest each point."""
        if len(self.samples) == 0:
            return np.full(len(points), -1)
        _, k = self.tree.query(np.asarray(points).reshape(-1, 3))
        return self.owner[k]
