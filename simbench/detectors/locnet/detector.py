"""LocNet + ViewAngleNet 6-DoF grasp detector (Chu, Zhu & Lin), trained in simbench.

Sees ``obs.rgb``, ``obs.depth`` (noisy), ``obs.K`` and ``obs.world_T_cam`` only:

1. :func:`simbench.detectors.locnet.targets.network_input` reduces the frame to 80×60 RGB-D (+ normals of the depth);
2. the shared encoder-decoder (:class:`simbench.detectors.locnet.net.LocNet`) gives the grasp-location
   heatmap ``P = σ(loc logits)`` and, at the heatmap peaks, the V·A = 400 view-angle
   probabilities ``Q = softmax(view-angle logits)``;
3. :func:`simbench.detectors.locnet.search.feasible_grasp_search` turns them into collision-free,
   non-empty grasps (paper widths and depth offsets, grasp NMS);
4. with ``fit`` (simbench's post-processing, as for the planar detectors:
   :func:`simbench.geometry.grasp_fit.fit_graspset`) each grasp's width and centre are
   re-measured from the observed cloud, its depth deepened to ``deepen_to`` where the gripper
   stays free, and colliding grasps dropped: the search keeps the sample nearest the surface,
   whose pads pinch only an object's top edge.

Weights: ``simbench/policies/locnet/model.pt`` (``simbench.api.weights.policy_path``) unless
``weights=PATH`` is given; they are trained by ``simbench train locnet``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.api.weights import policy_path
from simbench.detectors.locnet.net import LocNet, LocNetConfig
from simbench.detectors.locnet.search import SearchParams, feasible_grasp_search
from simbench.detectors.locnet.targets import network_input
from simbench.geometry.grasp_fit import FitConfig, fit_graspset
from simbench.nn.threads import torch_threads

__all__ = ["LocNetDetector", "LocNetDetectorConfig", "load_locnet"]


def load_locnet(path: str | Path) -> LocNet:
    """A :class:`LocNet` in eval mode from a ``model.pt`` written by ``simbench train locnet``."""
    ck = torch.load(Path(path), map_location="cpu", weights_only=True)
    model = LocNet(LocNetConfig.from_dict(ck["config"]))
    model.load_state_dict(ck["model"])
    return model.eval()


@dataclass(frozen=True)
class LocNetDetectorConfig:
    """Options of :class:`LocNetDetector` (``locnet[key=value;...]``, search knobs dotted:
    ``locnet[search.threshold=0.2]``)."""

    weights: str | None = option(None, "model.pt to load (default simbench/policies/locnet/model.pt)")
    threads: int | None = option(1, "torch threads inside detect (None or 0: unchanged)")
    search: SearchParams = option(SearchParams(), "the feasible grasp search on the network outputs")
    fit: bool = option(True, "fit centres, widths and depths to the observed cloud, drop colliding grasps")
    deepen_to: float = option(0.04, "with fit: deepest grasp depth tried (m)")
    width_margin: float = option(0.02, "with fit: added to a measured width (m)")
    oblique_score: float = option(0.5, "with fit: score factor of grasps meeting the outline outside the friction cone (1: off)")
    blind_score: float = option(1.0, "with fit: score factor of grasps whose swept fingers cross pixels without depth (1: off)")
    steep_score: float = option(0.5, "with fit: score factor of grasps approaching more than steep_deg from straight down (1: off; results/locnet/)")
    steep_deg: float = option(35.0, "with fit: the tilt from straight down above which steep_score applies (deg)")


@register("locnet")
class LocNetDetector(Detector):
    """LocNet + ViewAngleNet: location heatmap, view-angle classes, feasible grasp search."""

    Config = LocNetDetectorConfig

    def __init__(self, config: LocNetDetectorConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(LocNetDetectorConfig, config, options, "locnet")
        self.weights = Path(cfg.weights) if cfg.weights is not None else policy_path("locnet")
        self.model = load_locnet(self.weights)
        self.params = cfg.search
        self.threads = cfg.threads
        self.fit = FitConfig(width_margin=cfg.width_margin, recentre=True, deepen_to=cfg.deepen_to,
                             oblique_score=cfg.oblique_score, blind_score=cfg.blind_score,
                             steep_score=cfg.steep_score, steep_deg=cfg.steep_deg) if cfg.fit else None

    def detect(self, obs: Observation) -> GraspSet:
        cfg = self.model.config
        x = network_input(np.asarray(obs.rgb), np.asarray(obs.depth), np.asarray(obs.K), cfg.scale)
        with torch_threads(self.threads), torch.no_grad():
            logits, feats = self.model(torch.from_numpy(x)[None])
        prob = torch.sigmoid(logits[0]).numpy()

        def class_prob_at(v: np.ndarray, u: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                b = torch.zeros(len(v), dtype=torch.int64)
                q = self.model.view_angle_at(feats, b, torch.as_tensor(v), torch.as_tensor(u))
            return torch.softmax(q, dim=1).numpy()

        gs = feasible_grasp_search(obs.depth, obs.K, obs.world_T_cam, prob, class_prob_at,
                                   cfg.num_views, cfg.num_angles, cfg.scale, self.params)
        if self.fit is not None:
            gs = fit_graspset(gs, obs.depth, obs.K, obs.world_T_cam, self.fit)
        return gs
