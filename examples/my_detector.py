"""The README's plug-in example (kept identical; tests/test_cli_run.py runs it)."""
import numpy as np

from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet


class TopDownCentre(Detector):
    """Grasp the point nearest the camera straight down, closing along the image x axis."""

    name = "top_down_centre"

    def detect(self, obs: Observation) -> GraspSet:
        v, u = np.unravel_index(np.argmin(np.where(obs.depth > 0, obs.depth, np.inf)), obs.depth.shape)
        z = float(obs.depth[v, u])
        t = z * np.linalg.inv(obs.K) @ np.array([u, v, 1.0])  # back-project the pixel
        t[2] += 0.015  # aim a little below the top surface
        # Columns: approach = camera z (straight down the view), closing = camera x, z = x × y.
        R = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], dtype=float)
        return GraspSet.from_components(scores=[1.0], widths=[0.08], R=R[None], t=t[None])
