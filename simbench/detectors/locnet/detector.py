"""LocNet + ViewAngleNet 6-DoF grasp detector (seed 002: Chu, Zhu & Lin), trained in simbench.

Sees ``obs.rgb``, ``obs.depth`` (noisy), ``obs.K`` and ``obs.world_T_cam`` only:

1. :func:`simbench.detectors.locnet.targets.network_input` reduces the frame to 80×60 RGB-D (+ normals of the depth);
2. the shared encoder-decoder (:class:`simbench.detectors.locnet.net.LocNet`) gives the grasp-location
   heatmap ``P = σ(loc logits)`` and, at the heatmap peaks, the V·A = 400 view-angle
   probabilities ``Q = softmax(view-angle logits)``;
3. :func:`simbench.detectors.locnet.search.feasible_grasp_search` turns them into collision-free,
   non-empty grasps (paper widths and depth offsets, grasp NMS).

Weights: ``policies/locnet/model.pt`` (``simbench.api.weights.policy_path``) unless
``weights=PATH`` is given; they are trained by ``simbench train locnet``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from simbench.api.detector import Detector, Observation
from simbench.api.registry import register
from simbench.nn.threads import torch_threads
from simbench.api.grasps import GraspSet
from simbench.detectors.locnet.net import LocNet, LocNetConfig
from simbench.detectors.locnet.search import SearchParams, feasible_grasp_search
from simbench.detectors.locnet.targets import network_input
from simbench.api.weights import policy_path

__all__ = ["LocNetDetector", "load_locnet"]


def load_locnet(path: str | Path) -> LocNet:
    """A :class:`LocNet` in eval mode from a ``model.pt`` written by ``simbench train locnet``."""
    ck = torch.load(Path(path), map_location="cpu", weights_only=True)
    model = LocNet(LocNetConfig.from_dict(ck["config"]))
    model.load_state_dict(ck["model"])
    return model.eval()


@register("locnet")
class LocNetDetector(Detector):
    """LocNet + ViewAngleNet (seed 002): location heatmap, view-angle classes, feasible grasp search."""

    def __init__(self, weights: str | Path | None = None, num_threads: int | None = 1,
                 **search: float | tuple[float, ...]) -> None:
        self.weights = Path(weights) if weights is not None else policy_path("locnet")
        self.model = load_locnet(self.weights)
        self.params = SearchParams(**search)  # type: ignore[arg-type]
        self.num_threads = num_threads

    def detect(self, obs: Observation) -> GraspSet:
        cfg = self.model.config
        x = network_input(np.asarray(obs.rgb), np.asarray(obs.depth), np.asarray(obs.K), cfg.scale)
        with torch_threads(self.num_threads), torch.no_grad():
            logits, feats = self.model(torch.from_numpy(x)[None])
        prob = torch.sigmoid(logits[0]).numpy()

        def class_prob_at(v: np.ndarray, u: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                b = torch.zeros(len(v), dtype=torch.int64)
                q = self.model.view_angle_at(feats, b, torch.as_tensor(v), torch.as_tensor(u))
            return torch.softmax(q, dim=1).numpy()

        return feasible_grasp_search(obs.depth, obs.K, obs.world_T_cam, prob, class_prob_at,
                                     cfg.num_views, cfg.num_angles, cfg.scale, self.params)
