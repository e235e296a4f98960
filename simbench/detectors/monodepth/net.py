"""DepthNet: a compact U-Net that predicts metric depth from RGB and the table-plane prior.

Input (B, 6, H, W) at the network resolution (the camera image shrunk by
``DepthNetConfig.downsample``: 4 by default, 160 × 120 for the 640 × 480 wrist camera —
on a shared 2-core CPU a quarter of the pixels buys four times the training images):
RGB normalised ``(x/255 − 0.5)/0.25``, ``log(d_plane / 0.5 m)``, the plane-hit mask and
``log(H_cam / 0.5 m)`` (camera height above the table, a constant map;
:mod:`simbench.detectors.monodepth.geometry`). The net predicts each pixel's **height above the
table** ``h`` (metres; scene-intrinsic, the same from every viewpoint), turned into depth
exactly: along a pixel's ray the world z falls linearly with depth, from ``H_cam`` at the
camera to 0 at ``d_plane``, so

    d̂ = d_plane · (1 − h / H_cam),   log d̂ = log d_plane + log(1 − h/H_cam)

(``1 − h/H_cam`` clamped at 0.05). ``h = 0.1 m · head(features)`` with the 1 × 1 head
zero-initialised, so an untrained net predicts the bare table.

Encoder: 6 stages of two 3 × 3 conv-BN-ReLU (the first strided 2 from stage 1 on), widths
``channels`` (default 12/24/48/64/96/128: thin at full resolution, where a CPU pays most;
the 1/32 bottleneck sees whole objects and their shadows); decoder: bilinear ×2,
concatenate the skip, two conv-BN-ReLU, back to full resolution (U-Net, Ronneberger et al.
2015; bilinear up-sampling instead of transposed convs as in Monodepth2, Godard et al.
2019). ~1.0 M parameters, ~4 MB of float32.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["IN_CHANNELS", "DepthNet", "DepthNetConfig", "normalise_inputs"]

IN_CHANNELS = 6
HEIGHT_UNIT_M = 0.1  # head output 1 = 10 cm above the table (objects here are 3-25 cm tall)
LOG_REF_M = math.log(0.5)  # ~the benchmark camera height; centres the prior channel at 0


@dataclass(frozen=True)
class DepthNetConfig:
    """Architecture: encoder widths per stage and the camera-to-network shrink factor."""

    channels: tuple[int, ...] = (12, 24, 48, 64, 96, 128)
    downsample: int = 4

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DepthNetConfig:
        return cls(channels=tuple(int(c) for c in d["channels"]), downsample=int(d["downsample"]))


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


def normalise_inputs(rgb: torch.Tensor, d_plane: torch.Tensor, hit: torch.Tensor,
                     cam_height: torch.Tensor) -> torch.Tensor:
    """(B, 6, H, W) input from RGB (B, 3, H, W), prior and mask (B, 1, H, W), heights (B,) m."""
    x = (rgb.float() / 255.0 - 0.5) / 0.25
    hc = torch.log(cam_height.float().reshape(-1, 1, 1, 1)) - LOG_REF_M
    return torch.cat([x, torch.log(d_plane) - LOG_REF_M, hit.float(), hc.expand_as(d_plane)], 1)


class DepthNet(nn.Module):
    """U-Net over (RGB, plane prior, camera height) → height above table → log depth (module doc)."""

    def __init__(self, config: DepthNetConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or DepthNetConfig()
        ch = list(cfg.channels)
        self.enc = nn.ModuleList()
        cin = IN_CHANNELS
        for i, c in enumerate(ch):
            self.enc.append(nn.Sequential(_conv(cin, c, 1 if i == 0 else 2), _conv(c, c)))
            cin = c
        self.dec = nn.ModuleList(
            nn.Sequential(_conv(ch[i + 1] + ch[i], ch[i]), _conv(ch[i], ch[i]))
            for i in reversed(range(len(ch) - 1)))
        self.head = nn.Conv2d(ch[0], 1, 1)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    @property
    def multiple(self) -> int:
        """Input sizes are padded to a multiple of this (2 per strided stage)."""
        return 2 ** (len(self.config.channels) - 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 6, H, W) normalised input → (B, 1, H, W) log depth in metres."""
        h, w = x.shape[-2:]
        m = self.multiple
        ph, pw = (-h) % m, (-w) % m
        log_prior = x[:, 3:4] + LOG_REF_M
        cam_height = torch.exp(x[:, 5:6] + LOG_REF_M)
        y = F.pad(x, (0, pw, 0, ph), mode="replicate") if ph or pw else x
        skips = []
        for stage in self.enc:
            y = stage(y)
            skips.append(y)
        y = skips.pop()
        for block in self.dec:
            s = skips.pop()
            y = F.interpolate(y, size=s.shape[-2:], mode="bilinear", align_corners=False)
            y = block(torch.cat([y, s], 1))
        height = HEIGHT_UNIT_M * self.head(y)[..., :h, :w]
        return log_prior + torch.log((1.0 - height / cam_height).clamp_min(0.05))

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())
