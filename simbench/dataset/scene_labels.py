"""Scene-level grasp labels (GA-Grasp Appendix A.2.3; docs/references.md).

Object labels (object frame, :mod:`labels`) are moved by each object's settled pose into the
world; a grasp is removed when the AP gripper (:data:`~simbench.dataset.protocol.AP_GEOMETRY`)
collides with the table plane (GA-Grasp's fitted operation plane is exactly known here: the
table top ``z = table_height``) or with any object's samples, or when its pads hold no sample.
Per view, the labels whose centre projects inside the image (in front of the camera) are the
view's labels (:func:`in_view`).
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GRASP_COLUMNS, pose_matrix
from simbench.dataset.labels import LabelParams, label_rows, load_or_label
from simbench.dataset.protocol import SceneGeometry

__all__ = ["in_view", "rows_to_poses", "scene_labels"]

FloatArray = NDArray[np.float64]


def rows_to_poses(rows: FloatArray) -> FloatArray:
    """(N, 4, 4) grasp poses of 17-column rows (in the rows' frame)."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, GRASP_COLUMNS)
    return pose_matrix(r[:, 4:13].reshape(-1, 3, 3), r[:, 13:16])


def scene_labels(meshes: Sequence[tuple[FloatArray, NDArray[np.integer]]], poses: FloatArray,
                 table_height: float, cache: Path | None, params: LabelParams | None = None,
                 chunk: int = 20000) -> tuple[FloatArray, SceneGeometry, dict[str, int]]:
    """World-frame labels of a laid-out scene, the scene geometry, and filter counts.

    ``meshes[i]`` is object ``i``'s visual mesh (object frame), ``poses[i]`` its
    world_T_object; ``object_id`` of a row is ``i``.
    """
    params = params or LabelParams()
    ids = np.arange(len(meshes), dtype=np.int64)
    geo = SceneGeometry.build(list(meshes), poses, ids, table_height)
    parts = []
    for i, (v, f) in enumerate(meshes):
        labels = load_or_label(v, f, cache, params)
        parts.append(label_rows(labels, np.asarray(poses[i]), object_id=i))
    rows = np.concatenate(parts) if parts else np.zeros((0, GRASP_COLUMNS))
    keep = np.zeros(len(rows), dtype=bool)
    for s in range(0, len(rows), chunk):
        r = rows[s:s + chunk]
        P = rows_to_poses(r)
        ok = geo.collision_free(P, r[:, 1], r[:, 3])
        ok[ok] = geo.non_empty(P[ok], r[ok, 1], r[ok, 3])
        keep[s:s + chunk] = ok
    counts = {"object_labels": len(rows), "scene_labels": int(keep.sum())}
    return rows[keep], geo, counts


def in_view(rows_world: FloatArray, world_T_cam: FloatArray, K: FloatArray, width: int,
            height: int, min_z: float = 0.05) -> NDArray[np.bool_]:
    """(N,) grasp centres in front of the camera that project inside the image."""
    T = np.asarray(world_T_cam, dtype=np.float64)
    t = (np.asarray(rows_world)[:, 13:16] - T[:3, 3]) @ T[:3, :3]
    z = t[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = K[0, 0] * t[:, 0] / z + K[0, 2]
        v = K[1, 1] * t[:, 1] / z + K[1, 2]
    return (z > min_z) & (u >= -0.5) & (u < width - 0.5) & (v >= -0.5) & (v < height - 0.5)
