"""GG-CNN and GR-ConvNet: fully convolutional nets from an image to four per-pixel maps.

Both output ``(B, 4, S, S)``: quality Q, cos 2θ, sin 2θ and width/150 (the GG-CNN targets of
:mod:`simbench.detectors.planar.rectangles`), the same size as the input.

**GG-CNN** (Morrison, Corke, Leitner, "Closing the Loop for Robotic Grasping", RSS 2018,
Fig. 2): depth 300 × 300 → conv 9×9/3 (32) → conv 5×5/2 (16) → conv 3×3/2 (8) → transposed
conv 3×3/2 (8) → 5×5/2 (16) → 9×9/3 (32), ReLU after each, then one linear output conv per
map. Paddings are chosen so that 300 → 100 → 50 → 25 → 50 → 100 → 301; 2×2 output convs
then give 300 × 300: 62 420 parameters, the paper's count.

**GR-ConvNet** (Kumra, Joshi, Sahin, "Antipodal Robotic Grasping using Generative Residual
Convolutional Neural Network", IROS 2020, Fig. 2): n-channel 224 × 224 (RGB-D: 4) → conv 9×9/1
(C) → conv 4×4/2 (2C) → conv 4×4/2 (4C), batch norm + ReLU each → 5 residual blocks (two 3×3
convs of 4C with batch norm, identity skip) → transposed conv 4×4/2 (2C) → 4×4/2 (C) → 9×9/1
(C) → 2×2 output convs; 224 → 112 → 56 → 112 → 225 → 225 → 224. The paper's C = 32 (≈ 1.9 M parameters); ``channels`` sets C, the
shipped CPU model uses a reduced C (see its model card).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

__all__ = ["NetConfig", "GGCNN", "GRConvNet", "build_net", "INPUT_SIZE"]

INPUT_SIZE = {"ggcnn": 300, "grconvnet": 224}   # AAU handover thesis §4.2: 300 × 300 and 224 × 224
N_OUT = 4


@dataclass(frozen=True)
class NetConfig:
    """Which net, its input channels (1 = depth, 4 = RGB-D) and width ``channels``."""

    arch: str = "ggcnn"
    in_channels: int = 1
    channels: int = 32

    @property
    def size(self) -> int:
        """Input/output side in pixels."""
        return INPUT_SIZE[self.arch]


class _Heads(nn.Module):
    """The four linear 2×2 output convs (Q, cos 2θ, sin 2θ, width) as one 4-channel conv —
    the same function and parameters as four 1-channel convs. Input (S+1)², output S²."""

    def __init__(self, c: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(c, N_OUT, kernel_size=2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class GGCNN(nn.Module):
    """GG-CNN (Morrison et al. 2018): filters (32, 16, 8, 8, 16, 32), kernels (9, 5, 3, 3, 5, 9),
    strides (3, 2, 2, 2, 2, 3)."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        f = (32, 16, 8)
        self.body = nn.Sequential(
            nn.Conv2d(cfg.in_channels, f[0], 9, stride=3, padding=3), nn.ReLU(inplace=True),
            nn.Conv2d(f[0], f[1], 5, stride=2, padding=2), nn.ReLU(inplace=True),
            nn.Conv2d(f[1], f[2], 3, stride=2, padding=1), nn.ReLU(inplace=True),
            nn.ConvTranspose2d(f[2], f[2], 3, stride=2, padding=1, output_padding=1),
            nn.ReLU(inplace=True),
            nn.ConvTranspose2d(f[2], f[1], 5, stride=2, padding=2, output_padding=1),
            nn.ReLU(inplace=True),
            nn.ConvTranspose2d(f[1], f[0], 9, stride=3, padding=3, output_padding=1),
            nn.ReLU(inplace=True),
        )
        self.heads = _Heads(f[0])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.heads(self.body(x))


def _cbr(conv: nn.Module, c: int) -> nn.Sequential:
    return nn.Sequential(conv, nn.BatchNorm2d(c), nn.ReLU(inplace=True))


class _Residual(nn.Module):
    """``x + BN(conv(ReLU(BN(conv(x)))))`` with 3×3 convs (GR-ConvNet's residual block)."""

    def __init__(self, c: int) -> None:
        super().__init__()
        self.a = _cbr(nn.Conv2d(c, c, 3, padding=1), c)
        self.b = nn.Sequential(nn.Conv2d(c, c, 3, padding=1), nn.BatchNorm2d(c))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.b(self.a(x))


class GRConvNet(nn.Module):
    """GR-ConvNet (Kumra et al. 2020): 3 down convs, 5 residual blocks, 3 up convs, 2×2 heads."""

    def __init__(self, cfg: NetConfig) -> None:
        super().__init__()
        c = cfg.channels
        self.down = nn.Sequential(
            _cbr(nn.Conv2d(cfg.in_channels, c, 9, padding=4), c),
            _cbr(nn.Conv2d(c, 2 * c, 4, stride=2, padding=1), 2 * c),
            _cbr(nn.Conv2d(2 * c, 4 * c, 4, stride=2, padding=1), 4 * c),
        )
        self.res = nn.Sequential(*[_Residual(4 * c) for _ in range(5)])
        self.up = nn.Sequential(
            _cbr(nn.ConvTranspose2d(4 * c, 2 * c, 4, stride=2, padding=1), 2 * c),
            _cbr(nn.ConvTranspose2d(2 * c, c, 4, stride=2, padding=1, output_padding=1), c),
            nn.ConvTranspose2d(c, c, 9, padding=4),
        )
        self.heads = _Heads(c)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.heads(self.up(self.res(self.down(x))))


def build_net(cfg: NetConfig) -> nn.Module:
    """The network ``cfg.arch`` (``ggcnn`` or ``grconvnet``)."""
    if cfg.arch == "ggcnn":
        return GGCNN(cfg)
    if cfg.arch == "grconvnet":
        return GRConvNet(cfg)
    raise ValueError(f"unknown planar net {cfg.arch!r}; expected ggcnn or grconvnet")
