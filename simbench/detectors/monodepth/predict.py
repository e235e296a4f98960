"""Full-frame metric depth from one RGB image, with Tan et al.'s two-estimate refinement.

Tan et al. (§III.A, eqs. 1-3; docs/references.md) run two depth networks (DPT and iDisc) and keeps
their mean only where they agree:

    δ(u, v) = |D₁ − D₂|,   D̄ = (D₁ + D₂)/2,   I_d = D̄ if δ < τ else NaN (here: 0 = invalid)

Here D₁ and D₂ come from one :class:`~simbench.detectors.monodepth.net.DepthNet` run on the image and
on its mirror image (D₂ = mirror of the prediction on the mirrored input; the net is trained
with flips, so both are estimates of the same scene) — the flip-consistency estimate of
Monodepth's post-processing (Godard et al. 2017) standing in for a second network. Pixels
where the two disagree (object edges, unsure glass) become holes instead of ramps.

The net runs at the camera resolution shrunk by ``downsample``; its log depth is bilinearly
up-sampled back (``align_corners=False`` matches the block geometry of
:func:`~simbench.detectors.monodepth.geometry.scale_intrinsics`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray

from simbench.detectors.monodepth.geometry import (
    camera_height,
    plane_prior,
    scale_intrinsics,
    shrink_rgb,
)
from simbench.detectors.monodepth.net import DepthNet, DepthNetConfig, normalise_inputs

__all__ = ["DEFAULT_TAU_M", "DepthPrediction", "load_depth_model", "predict_depth"]

DEFAULT_TAU_M = 0.01  # Tan et al.'s τ (eq. 3); its value is not given there — chosen here, see card
MODEL_FORMAT = "simbench.monodepth/1"


@dataclass(frozen=True)
class DepthPrediction:
    """(H, W) float32 metres: refined depth (0 where δ ≥ τ), mean D̄ and disagreement δ."""

    depth: NDArray[np.float32]
    mean: NDArray[np.float32]
    disagreement: NDArray[np.float32]


def load_depth_model(path: str | Path) -> DepthNet:
    """A :class:`DepthNet` in eval mode from a ``model.pt`` written by ``simbench train monodepth``."""
    blob = torch.load(Path(path), map_location="cpu", weights_only=True)
    if not isinstance(blob, dict) or blob.get("format") != MODEL_FORMAT:
        raise ValueError(f"{path} is not a monodepth model ({MODEL_FORMAT})")
    model = DepthNet(DepthNetConfig.from_dict(blob["config"]))
    model.load_state_dict(blob["model"])
    return model.to(memory_format=torch.channels_last).eval()


def network_input(rgb: NDArray[np.uint8], K: NDArray[np.float64], world_T_cam: NDArray[np.float64],
                  downsample: int, table_z: float) -> torch.Tensor:
    """(1, 6, H/f, W/f) input of a full camera frame (see :mod:`simbench.detectors.monodepth.net`)."""
    small = shrink_rgb(np.asarray(rgb, dtype=np.uint8), downsample)
    h, w = small.shape[:2]
    d_plane, hit = plane_prior(scale_intrinsics(K, downsample), world_T_cam, h, w, table_z)
    return normalise_inputs(torch.from_numpy(np.ascontiguousarray(small)).permute(2, 0, 1)[None],
                            torch.from_numpy(d_plane)[None, None], torch.from_numpy(hit)[None, None],
                            torch.tensor([camera_height(world_T_cam, table_z)]))


@torch.no_grad()
def predict_depth(model: DepthNet, rgb: NDArray[np.uint8], K: NDArray[np.float64],
                  world_T_cam: NDArray[np.float64], table_z: float = 0.0,
                  tau: float = DEFAULT_TAU_M) -> DepthPrediction:
    """Depth of a full (H, W) frame from its RGB and camera only (eqs. 1-3 above).

    ``tau = inf`` keeps every pixel (D̄ everywhere). Rows/columns past the last full block
    (H or W not a multiple of ``downsample``) take the nearest predicted value.
    """
    H, W = rgb.shape[:2]
    f = model.config.downsample
    x = network_input(rgb, K, world_T_cam, f, table_z)
    was_training = model.training
    model.eval()
    log_d = model(torch.cat([x, x.flip(-1)]).contiguous(memory_format=torch.channels_last))
    model.train(was_training)
    log_d = torch.cat([log_d[:1], log_d[1:].flip(-1)])
    h, w = log_d.shape[-2:]
    up = F.interpolate(log_d, size=(h * f, w * f), mode="bilinear", align_corners=False)
    if (h * f, w * f) != (H, W):
        up = F.pad(up, (0, W - w * f, 0, H - h * f), mode="replicate")
    d1, d2 = torch.exp(up[0, 0]).numpy(), torch.exp(up[1, 0]).numpy()
    delta = np.abs(d1 - d2).astype(np.float32)
    mean = (0.5 * (d1 + d2)).astype(np.float32)
    depth = np.where(delta < tau, mean, 0.0).astype(np.float32)
    return DepthPrediction(depth, mean, delta)
