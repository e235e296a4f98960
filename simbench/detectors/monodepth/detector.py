"""RGB-only grasping: a learned depth estimate of ``obs.rgb`` fed to the antipodal detector.

Seed 001's premise (Tan et al., "Attention-Based Grasp Detection With Monocular Depth
Estimation"): predict depth from a colour image and detect 6-DoF grasps on the predicted
cloud, so no depth sensor is needed. Here:

1. :func:`simbench.detectors.monodepth.predict.predict_depth`: the shipped
   :class:`~simbench.detectors.monodepth.net.DepthNet` (trained on simbench RGB → true depth, glass
   included) predicts metric depth from ``obs.rgb`` and the camera pose (``obs.K``,
   ``obs.world_T_cam``) with the table plane (``table_z``, a workcell constant: z = 0 in
   table4) as its scale prior; seed 001's refinement (eqs. 1-3) keeps pixels where two
   estimates (image and mirror image) agree within ``tau``;
2. a new :class:`Observation` with that depth (same RGB, camera; no ground truth) goes to
   :class:`~simbench.detectors.antipodal.AntipodalDetector`.

``obs.depth`` (the sensor) and ``obs.privileged`` are never read. Seed 001's attention
fusion (VGG/GGV) and VoteGrasp voting are not implemented (docs/detectors/monodepth.md).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from simbench.detectors.antipodal import AntipodalDetector
from simbench.api.detector import Detector, Observation
from simbench.api.registry import register
from simbench.nn.threads import torch_threads
from simbench.api.grasps import GraspSet
from simbench.detectors.monodepth.predict import (
    DEFAULT_TAU_M,
    DepthPrediction,
    load_depth_model,
    predict_depth,
)
from simbench.api.weights import policy_path

__all__ = ["MonoDepthDetector"]


@register("monodepth")
class MonoDepthDetector(Detector):
    """RGB only: learned monocular depth (seed 001's premise) -> antipodal grasps."""

    def __init__(self, weights: str | Path | None = None, tau: float = DEFAULT_TAU_M,
                 table_z: float = 0.0, threads: int | None = None, seed: int = 0,
                 **antipodal: Any) -> None:
        self.weights = Path(weights) if weights is not None else policy_path("monodepth")
        self.model = load_depth_model(self.weights)
        self.tau = tau
        self.table_z = table_z
        self.threads = threads
        self.grasper = AntipodalDetector(seed=seed, **antipodal)

    def reset(self, seed: int) -> None:
        """Re-seed the antipodal sampler."""
        self.grasper.reset(seed)

    def predict(self, obs: Observation) -> DepthPrediction:
        """Depth of ``obs`` from its RGB and camera only."""
        with torch_threads(self.threads):
            return predict_depth(self.model, obs.rgb, obs.K, obs.world_T_cam, self.table_z, self.tau)

    def detect(self, obs: Observation) -> GraspSet:
        pred = self.predict(obs)
        seen = Observation(rgb=obs.rgb, depth=pred.depth, K=obs.K, world_T_cam=obs.world_T_cam)
        return self.grasper.detect(seen)
