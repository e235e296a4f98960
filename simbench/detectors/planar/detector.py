"""The detector behind ``ggcnn`` and ``grconvnet``: crop → net → maps → top-down grasps.

``detect(obs)``: the centre crop of the noisy depth (and colour for RGB-D) as in training
(:mod:`simbench.detectors.planar.crops`), one forward pass, then :func:`~simbench.detectors.planar.decode.decode_maps`:
peaks of the smoothed Q map (NMS window ``2·min_distance+1`` crop pixels, Q > ``threshold``,
at most ``max_grasps``) → 6-DoF grasps along the optical axis, camera frame, fingertips 2 cm
beyond the peak's surface point. With ``fit`` (default) simbench's post-processing follows
(:mod:`simbench.geometry.grasp_fit`, not the papers'): each grasp is centred between the
outermost points its pads will meet, its width re-measured on the observed cloud
(+ ``width_margin``), its depth the deepest free one up to ``deepen_to``, and grasps whose
gripper would hit the cloud or the table are dropped. The returned set is validated
(:meth:`GraspSet.validate`). Never reads ``obs.privileged``; never imports MuJoCo.

The forward pass runs on ``threads`` torch threads (default 1: the benchmark runs episodes in
parallel workers, and on a loaded 2-core machine one thread was 10× faster than torch's
default of 2 for GR-ConvNet — 0.4 s vs 4.2 s a frame, measured here); ``None`` keeps torch's.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.weights import policy_path
from simbench.detectors.planar.crops import centre_crop, depth_input, rgb_input
from simbench.detectors.planar.decode import decode_maps
from simbench.detectors.planar.nets import NetConfig, build_net
from simbench.geometry.grasp_fit import FitConfig, fit_graspset
from simbench.nn.threads import torch_threads

__all__ = ["PlanarConfig", "PlanarDetector", "load_net"]


def load_net(path: Path | str) -> tuple[torch.nn.Module, NetConfig]:
    """A trained planar net in eval mode and its config from ``model.pt``."""
    blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    cfg = NetConfig(**blob["config"])
    net = build_net(cfg)
    net.load_state_dict(blob["model"])
    net.eval()
    return net, cfg


@dataclass(frozen=True)
class PlanarConfig:
    """Options of the planar detectors (``ggcnn[key=value;...]``, ``grconvnet[...]``)."""

    weights: str | None = option(None, "model.pt to load (default simbench/policies/<name>/model.pt)")
    threshold: float = option(0.1, "lowest quality-map peak taken as a grasp")
    min_distance: int = option(5, "fewest crop pixels between two peaks")
    max_grasps: int = option(50, "most grasps returned, best first")
    threads: int | None = option(1, "torch threads inside detect (None or 0: unchanged)")
    fit: bool = option(True, "fit centres, widths and depths to the observed cloud, drop colliding grasps")
    deepen_to: float = option(0.04, "with fit: deepest grasp depth tried (m)")
    width_margin: float = option(0.02, "with fit: added to a measured width (m)")
    oblique_score: float = option(0.5, "with fit: score factor of grasps meeting the outline outside the friction cone (1: off)")
    blind_score: float = option(1.0, "with fit: score factor of grasps whose swept fingers cross pixels without depth (1: off)")


class PlanarDetector(Detector):
    """Shared GG-CNN / GR-ConvNet detector; subclasses set ``arch`` (the policy folder name)."""

    arch: ClassVar[str] = ""

    Config: ClassVar[type] = PlanarConfig

    def __init__(self, config: PlanarConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(PlanarConfig, config, options, self.arch)
        weights, threshold, min_distance = cfg.weights, cfg.threshold, cfg.min_distance
        max_grasps, threads = cfg.max_grasps, cfg.threads
        path = Path(weights) if weights is not None else policy_path(self.arch)
        self.weights = path  # hashed into a run's configuration (policies.weights_digest)
        self.net, self.cfg = load_net(path)
        if self.cfg.arch != self.arch:
            raise ValueError(f"{path} holds a {self.cfg.arch} model, not {self.arch}")
        self.threshold, self.min_distance, self.max_grasps = threshold, min_distance, max_grasps
        self.threads = threads
        self.fit = FitConfig(width_margin=cfg.width_margin, recentre=True, deepen_to=cfg.deepen_to,
                             oblique_score=cfg.oblique_score, blind_score=cfg.blind_score) if cfg.fit else None

    def maps(self, obs: Observation) -> tuple[np.ndarray, np.ndarray]:
        """Raw network output (4, S, S) and the crop's inpainted metric depth (S, S)."""
        crop = centre_crop(obs.height, obs.width, self.cfg.size)
        d_in, metric = depth_input(obs.depth, crop)
        x = d_in[None] if self.cfg.in_channels == 1 else np.concatenate(
            [d_in[None], rgb_input(obs.rgb, crop)])
        with torch_threads(self.threads), torch.inference_mode():
            out = self.net(torch.from_numpy(np.ascontiguousarray(x))[None])[0].numpy()
        return out, metric

    def detect(self, obs: Observation) -> GraspSet:
        """Up to ``max_grasps`` top-down grasps, best Q first, camera frame."""
        out, metric = self.maps(obs)
        crop = centre_crop(obs.height, obs.width, self.cfg.size)
        gs = decode_maps(out, crop, metric, obs.K, self.threshold, self.min_distance,
                         self.max_grasps)
        if self.fit is not None:
            gs = fit_graspset(gs, obs.depth, obs.K, obs.world_T_cam, self.fit)
        gs.validate()
        return gs
