"""RGB-only grasping: a learned depth estimate of ``obs.rgb`` fed to the antipodal detector.

Tan et al.'s premise ("Attention-Based Grasp Detection With Monocular Depth Estimation";
docs/references.md): predict depth from a colour image and detect 6-DoF grasps on the
predicted cloud, so no depth sensor is needed. Here:

1. :func:`simbench.detectors.monodepth.predict.predict_depth`: the shipped
   :class:`~simbench.detectors.monodepth.net.DepthNet` (trained on simbench RGB → true depth, glass
   included) predicts metric depth from ``obs.rgb`` and the camera pose (``obs.K``,
   ``obs.world_T_cam``) with the table plane (``table_z``, a workcell constant: z = 0 in
   table4) as its scale prior; Tan et al.'s refinement (eqs. 1-3) keeps pixels where two
   estimates (image and mirror image) agree within ``tau``;
2. a new :class:`Observation` with that depth (same RGB, camera; no ground truth) goes to
   :class:`~simbench.detectors.antipodal.AntipodalDetector`.

``obs.depth`` (the sensor) and ``obs.privileged`` are never read. Tan et al.'s attention
fusion (VGG/GGV) and VoteGrasp voting are not implemented (docs/detectors/monodepth.md).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.api.weights import policy_path
from simbench.detectors.antipodal import AntipodalConfig, AntipodalDetector
from simbench.detectors.monodepth.predict import (
    DEFAULT_TAU_M,
    DepthPrediction,
    load_depth_model,
    predict_depth,
)
from simbench.nn.threads import torch_threads

__all__ = ["MonoDepthConfig", "MonoDepthDetector"]


@dataclass(frozen=True)
class MonoDepthConfig:
    """Options of :class:`MonoDepthDetector` (``monodepth[key=value;...]``)."""

    weights: str | None = option(None, "model.pt to load (default simbench/policies/monodepth/model.pt)")
    tau: float = option(DEFAULT_TAU_M, "refinement threshold between the two depth estimates (m)")
    table_z: float = option(0.0, "world height of the table plane, the depth prior (m)")
    threads: int | None = option(None, "torch threads inside detect (None or 0: unchanged)")
    seed: int = option(0, "the grasper's extra sampling seed")
    grasper: AntipodalConfig = option(AntipodalConfig(), "the antipodal sampler run on the predicted depth")


@register("monodepth")
class MonoDepthDetector(Detector):
    """RGB only: learned monocular depth (Tan et al.'s premise) -> antipodal grasps."""

    Config = MonoDepthConfig

    def __init__(self, config: MonoDepthConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(MonoDepthConfig, config, options, "monodepth")
        self.weights = Path(cfg.weights) if cfg.weights is not None else policy_path("monodepth")
        self.model = load_depth_model(self.weights)
        self.tau = cfg.tau
        self.table_z = cfg.table_z
        self.threads = cfg.threads
        self.grasper = AntipodalDetector(replace(cfg.grasper, seed=cfg.seed))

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
