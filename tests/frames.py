"""A real rendered wrist frame for detector tests, and a check that grasps land on objects.

``rendered_frame(track, scene)`` builds a table4 scene, drops and settles its objects (trial
0, seed 0), and renders the wrist RGB-D frame with the suite's depth noise, exactly as
``simbench run`` shows it to a detector, with ground truth attached (``obs.privileged``) so
tests can check results. It is cached per (track, scene) for the test session.
"""

from __future__ import annotations

import functools

import numpy as np

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.detector import Observation
from simbench.api.grasps import GraspSet
from simbench.harness.episode import scene_frame
from simbench.world.suite import load_suite


@functools.lru_cache(maxsize=4)
def rendered_frame(track: str = "general", scene: int = 1) -> Observation:
    """The first wrist frame of table4 ``track`` ``scene`` (trial 0, seed 0), privileged attached."""
    return scene_frame(load_suite("table4"), track, scene)


def object_points_cam(obs: Observation) -> np.ndarray:
    """(P, 3) camera-frame points of object pixels, from the CLEAN depth and segmentation."""
    priv = obs.privileged
    assert priv is not None
    v, u = np.nonzero((priv.segmentation >= 0) & (priv.clean_depth > 0))
    z = priv.clean_depth[v, u].astype(np.float64)
    K = obs.K
    return np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)


def fraction_on_objects(grasps: GraspSet, obs: Observation, radius: float = 0.02) -> float:
    """Share of grasps whose centre ``t`` lies within ``radius`` of a visible object surface point."""
    if len(grasps) == 0:
        return 0.0
    pts = object_points_cam(obs)[::7]
    t = grasps.array[:, 13:16]
    d2 = ((t[:, None, :] - pts[None, :, :]) ** 2).sum(-1).min(axis=1)
    return float(np.mean(d2 <= radius * radius))
