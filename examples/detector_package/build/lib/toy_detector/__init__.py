"""A minimal pip-installable simbench detector (see examples/detector_package/README.md)."""

from __future__ import annotations

import numpy as np

from simbench.api import Detector, GraspSet, Observation

__all__ = ["TopDownNearest"]


class TopDownNearest(Detector):
    """Toy: grasp the depth point nearest the camera straight down, closing along image x."""

    name = "toy_top_down"

    def detect(self, obs: Observation) -> GraspSet:
        depth = obs.depth
        v, u = np.unravel_index(np.argmin(np.where(depth > 0, depth, np.inf)), depth.shape)
        t = float(depth[v, u]) * np.linalg.inv(obs.K) @ np.array([u, v, 1.0])
        t[2] += 0.015  # a little below the top surface
        R = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)  # approach = camera z
        return GraspSet.from_components(scores=[1.0], widths=[0.08], R=R[None], t=t[None])
