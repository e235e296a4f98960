"""LocNet + ViewAngleNet: one small encoder-decoder CNN with two per-pixel heads (Chu et al. §2).

The paper builds both nets on a ResNet-50 FPN encoder-decoder (ImageNet-pretrained) over
full RGB-D frames. Here, to train in minutes on one CPU core with nothing downloaded:

* input ``(B, 8, 60, 80)`` (:func:`simbench.detectors.locnet.targets.network_input`);
* encoder: 4 stages of two 3×3 conv–BN–ReLU, channels ``channels`` = (16, 32, 64, 96),
  2×2 max-pool between stages (strides 1, 2, 4, 8); decoder: bilinear ×2 upsampling,
  concatenation with the encoder skip (U-Net style, standing in for the FPN's lateral
  fusion) and two 3×3 conv–BN–ReLU, back to stride 1 with ``channels[0]`` features;
* **one shared backbone** for both nets ("Both LocNet and ViewAngleNet share the same
  backbone network", §2; sharing its weights is our reading, it halves the CPU cost);
* LocNet head: 3×3 conv–ReLU + 1×1 conv → 1 logit per pixel (binary per-pixel
  classification, §2.1; trained against the soft heatmap with BCE);
* ViewAngleNet head: 1×1 conv–ReLU + 1×1 conv → V·A logits per pixel (classification over
  V = 100 views × A = 4 angles = 400 classes, §2.2, §4.2; probabilities are the softmax,
  see :mod:`simbench.detectors.locnet.train` for why not the paper's independent sigmoids).
  Evaluated on gathered pixel features (:meth:`LocNet.view_angle_at`, the same 1×1
  convolutions): at labelled pixels in training, at the heatmap peaks at inference.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import torch
from torch import nn
from torch.nn import functional as F

from simbench.detectors.locnet.targets import NUM_ANGLES, NUM_VIEWS, SCALE

__all__ = ["LocNet", "LocNetConfig"]


@dataclass(frozen=True)
class LocNetConfig:
    """Network shape; stored in ``model.pt`` so a checkpoint rebuilds its own net."""

    in_channels: int = 8
    channels: tuple[int, ...] = field(default=(16, 32, 64, 96))
    va_hidden: int = 64
    num_views: int = NUM_VIEWS
    num_angles: int = NUM_ANGLES
    scale: int = SCALE

    @property
    def num_classes(self) -> int:
        return self.num_views * self.num_angles

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LocNetConfig:
        d = dict(d)
        d["channels"] = tuple(d["channels"])
        return cls(**d)


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
    )


class LocNet(nn.Module):
    """Shared U-Net backbone + location (1) and view-angle (V·A) heads, per pixel."""

    def __init__(self, config: LocNetConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or LocNetConfig()
        ch = list(cfg.channels)
        self.enc = nn.ModuleList([_block(cfg.in_channels, ch[0])]
                                 + [_block(ch[i - 1], ch[i]) for i in range(1, len(ch))])
        self.dec = nn.ModuleList([_block(ch[i + 1] + ch[i], ch[i]) for i in range(len(ch) - 1)])
        self.loc_head = nn.Sequential(nn.Conv2d(ch[0], ch[0], 3, padding=1), nn.ReLU(inplace=True),
                                      nn.Conv2d(ch[0], 1, 1))
        self.va_head = nn.Sequential(nn.Conv2d(ch[0], cfg.va_hidden, 1), nn.ReLU(inplace=True),
                                     nn.Conv2d(cfg.va_hidden, cfg.num_classes, 1))
        # Prior-probability bias init (Lin et al. 2017, RetinaNet §3.3): start the location
        # sigmoid near the labelled share of pixels (~10 %, σ(−2) = 0.12) instead of 0.5.
        nn.init.constant_(self.loc_head[2].bias, -2.0)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """``(B, channels[0], h, w)`` decoder features; ``h, w`` divisible by 2^(stages−1)."""
        skips = []
        for i, enc in enumerate(self.enc):
            x = enc(x if i == 0 else F.max_pool2d(x, 2))
            skips.append(x)
        for i in range(len(self.dec) - 1, -1, -1):
            x = F.interpolate(x, size=skips[i].shape[-2:], mode="bilinear", align_corners=False)
            x = self.dec[i](torch.cat([x, skips[i]], dim=1))
        return x

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Location logits ``(B, h, w)`` and decoder features (for :meth:`view_angle_at`)."""
        f = self.features(x)
        return self.loc_head(f)[:, 0], f

    def view_angle_at(self, feats: torch.Tensor, b: torch.Tensor, v: torch.Tensor,
                      u: torch.Tensor) -> torch.Tensor:
        """``(P, V·A)`` view-angle logits at pixels ``(b, v, u)`` (the 1×1 head on gathered features)."""
        g = feats[b, :, v, u]                                   # (P, C)
        w1, b1 = self.va_head[0].weight[:, :, 0, 0], self.va_head[0].bias
        w2, b2 = self.va_head[2].weight[:, :, 0, 0], self.va_head[2].bias
        return F.relu(g @ w1.T + b1) @ w2.T + b2

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())
