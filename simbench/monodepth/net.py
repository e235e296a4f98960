"""DepthNet: a compact U-Net that predicts metric depth from RGB and the table-plane prior.

Input (B, 5, H, W) at the network resolution (the camera image shrunk by
``DepthNetConfig.downsample``, 320 × 240 for the 640 × 480 wrist camera):
RGB normalised ``(x/255 − 0.5)/0.25``, ``log(d_plane / 0.5 m)`` and the plane-hit mask
(:mod:`simbench.monodepth.geometry`). Output: log depth

    log d̂ = log d_plane + r,   r = head(U-Net features)

with the 1 × 1 head zero-initialised, so an untrained net predicts the bare table.

Encoder: 6 stages of two 3 × 3 conv-BN-ReLU (the first strided 2 from stage 1 on), widths
``channels`` (default 12/24/48/64/96/128: thin at full resolution, where a CPU pays most;
the 1/32 bottleneck sees whole objects and their shadows); decoder: bilinear ×2, concatenate the skip, two
conv-BN-ReLU, back to full resolution (U-Net, Ronneberger et al. 2015; bilinear up-sampling
instead of transposed convs as in Monodepth2, Godard et al. 2019). ~1.0 M parameters,
~4 MB of float32.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["IN_CHANNELS", "DepthNet", "DepthNetConfig", "normalise_inputs"]

IN_CHANNELS = 5
LOG_REF_M = math.log(0.5)  # ~the benchmark camera height; centres the prior channel at 0


@dataclass(frozen=True)
class DepthNetConfig:
    """Architecture: encoder widths per stage and the camera-to-network shrink factor."""

    channels: tuple[int, ...] = (12, 24, 48, 64, 96, 128)
    downsample: int = 2

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DepthNetConfig:
        return cls(channels=tuple(int(c) for c in d["channels"]), downsample=int(d["downsample"]))


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


def normalise_inputs(rgb: torch.Tensor, d_plane: torch.Tensor, hit: torch.Tensor) -> torch.Tensor:
    """(B, 5, H, W) network input from uint8/float RGB (B, 3, H, W), prior and mask (B, 1, H, W)."""
    x = (rgb.float() / 255.0 - 0.5) / 0.25
    return torch.cat([x, torch.log(d_plane) - LOG_REF_M, hit.float()], 1)


class DepthNet(nn.Module):
    """U-Net over (RGB, plane prior) → log depth (see the module doc)."""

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
        """(B, 5, H, W) normalised input → (B, 1, H, W) log depth in metres."""
        h, w = x.shape[-2:]
        m = self.multiple
        ph, pw = (-h) % m, (-w) % m
        log_prior = x[:, 3:4] + LOG_REF_M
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
        r = self.head(y)[..., :h, :w]
        return log_prior + r

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())
