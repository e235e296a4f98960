"""Random grasps around boxes on a table, and brute-force point-in-box answers to check against."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def box_scene(seed: int, n_grasps: int = 150) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A table of points with two boxes on it, and grasps aimed around them at random tilts."""
    rng = np.random.default_rng(seed)
    table = np.c_[rng.uniform(-0.15, 0.15, 3000), rng.uniform(-0.15, 0.15, 3000), np.zeros(3000)]
    boxes = [np.c_[rng.uniform(cx - 0.02, cx + 0.02, 1500), rng.uniform(-0.03, 0.03, 1500),
                   rng.uniform(0.0, 0.06, 1500)] for cx in (-0.04, 0.05)]
    cloud = np.concatenate([table, *boxes])
    # Approach x mostly downward, tilted up to 60°, random in-plane angle; centres near the tops.
    down = Rotation.from_euler("y", 90, degrees=True)
    tilt = Rotation.from_rotvec(rng.normal(size=(n_grasps, 3)) * 0.5)
    R = (tilt * down * Rotation.from_euler("x", rng.uniform(0, np.pi, (n_grasps, 1)))).as_matrix()
    poses = np.tile(np.eye(4), (n_grasps, 1, 1))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = np.c_[rng.uniform(-0.08, 0.09, n_grasps), rng.uniform(-0.04, 0.04, n_grasps),
                            rng.uniform(0.03, 0.09, n_grasps)]
    return cloud, poses, rng.uniform(0.0, 0.085, n_grasps), rng.uniform(0.0, 0.04, n_grasps)


def grasp_frame_points(cloud: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, M, 3) every point in every grasp frame."""
    return np.einsum("nji,nmj->nmi", poses[:, :3, :3], cloud[None] - poses[:, None, :3, 3])


def inside_boxes(local: np.ndarray, centres: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(N, B, M) point m inside box b of grasp n."""
    return np.all(np.abs(local[:, None] - centres[:, :, None]) <= half[:, :, None], axis=-1)
