"""Grasp labels binned by approach view, in-plane angle and depth (GraspNet's discretisation).

A 6-DoF grasp ``R = [a c a×c]`` (approach ``a``, closing ``c``) is binned by

- **view**: the nearest of ``V`` Fibonacci-sphere view points ``u`` to ``−a``;
- **angle**: ``θ`` with ``R = R(a, 0)·R_x(θ)``, mod π (parallel-jaw symmetry), to the nearest
  of ``A`` steps ``k·π/A``;
- **depth**: the nearest of ``D`` gripper depths ``0.01·(k+1)`` m.

Shared by the GA-Grasp and LocNet training targets (torch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

__all__ = ["LabelBins", "angle_bin", "bin_labels", "fibonacci_views", "grasp_angles", "grasp_depths",
           "viewpoint_to_matrix"]


def fibonacci_views(num_views: int, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(V, 3) unit view points on the Fibonacci sphere (GraspNet ``generate_views``)."""
    phi = (math.sqrt(5.0) - 1.0) / 2.0
    i = torch.arange(num_views, dtype=torch.float64)
    z = (2.0 * i + 1.0) / num_views - 1.0
    r = torch.sqrt(torch.clamp(1.0 - z * z, min=0.0))
    x = r * torch.cos(2.0 * math.pi * i * phi)
    y = r * torch.sin(2.0 * math.pi * i * phi)
    return torch.stack([x, y, z], dim=1).to(dtype)



def grasp_angles(num_angles: int) -> torch.Tensor:
    """In-plane angles ``θ_a = a·π/A`` (A,)."""
    return torch.arange(num_angles, dtype=torch.float32) * (math.pi / num_angles)



def grasp_depths(num_depths: int) -> torch.Tensor:
    """Gripper depths ``d_k = 0.01·(k + 1)`` m (D,) (GraspNet: 0.01..0.04)."""
    return 0.01 * (torch.arange(num_depths, dtype=torch.float32) + 1.0)



def viewpoint_to_matrix(approach: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rotation matrices (..., 3, 3) from approach vectors (..., 3) and in-plane angles (...).

    ``R = [x y z] R_x(θ)`` with ``x = a/‖a‖``, ``y ⟂ x`` horizontal, ``z = x × y``
    (graspnetAPI ``batch_viewpoint_params_to_matrix``); ``det R = +1``.
    """
    x = approach / approach.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    y = torch.stack([-x[..., 1], x[..., 0], torch.zeros_like(x[..., 0])], dim=-1)
    yn = y.norm(dim=-1, keepdim=True)
    fallback = torch.tensor([0.0, 1.0, 0.0], dtype=x.dtype, device=x.device).expand_as(
        y
    )
    y = torch.where(yn > 1e-8, y / yn.clamp_min(1e-12), fallback)
    z = torch.cross(x, y, dim=-1)
    R2 = torch.stack([x, y, z], dim=-1)  # columns
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(c), torch.zeros_like(c)
    R1 = torch.stack(
        [
            torch.stack([one, zero, zero], -1),
            torch.stack([zero, c, -s], -1),
            torch.stack([zero, s, c], -1),
        ],
        dim=-2,
    )
    return R2 @ R1


@dataclass
class LabelBins:
    """Camera-frame labels reduced to what the per-seed targets need (torch, one view)."""

    centre: torch.Tensor  # (L, 3) float32
    view: torch.Tensor  # (L,) int64 index into the V Fibonacci views
    angle: torch.Tensor  # (L,) int64 in [0, A)
    depth: torch.Tensor  # (L,) int64 in [0, D)
    score: torch.Tensor  # (L,) float32 in (0, 1]
    width: torch.Tensor  # (L,) float32 metres
    approach: torch.Tensor  # (L, 3) float32, R[:, 0]
    closing: torch.Tensor  # (L, 3) float32, R[:, 1]

    def to(self, device: torch.device | str) -> LabelBins:
        return LabelBins(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))

    def __len__(self) -> int:
        return int(self.centre.shape[0])



def angle_bin(R0: torch.Tensor, closing: torch.Tensor, num_angles: int) -> torch.Tensor:
    """Bin of the in-plane angle of a closing axis ``c`` in the frame ``R₀ = R(a, 0)``.

    ``R = R₀·R_x(θ)`` gives ``R₀ᵀc = (0, cos θ, sin θ)``, so ``θ = atan2(R₀[:, 2]·c, R₀[:, 1]·c)``,
    taken mod π (parallel-jaw symmetry) and rounded to the nearest ``k·π/A`` (cyclic).
    """
    theta = torch.atan2((R0[:, :, 2] * closing).sum(-1), (R0[:, :, 1] * closing).sum(-1)) % math.pi
    return torch.round(theta / (math.pi / num_angles)).to(torch.int64) % num_angles



def bin_labels(
    rows: NDArray[np.floating], num_views: int, num_angles: int, num_depths: int
) -> LabelBins:
    """Bin camera-frame 17-column rows by (view, angle, depth); keeps only score > 0.

    See the module docstring for the binning.
    """
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 17)
    r = r[r[:, 0] > 0]
    if len(r) == 0:
        z = torch.zeros(0, dtype=torch.int64)
        return LabelBins(torch.zeros(0, 3), z, z.clone(), z.clone(), torch.zeros(0), torch.zeros(0),
                         torch.zeros(0, 3), torch.zeros(0, 3))
    R = torch.from_numpy(r[:, 4:13].reshape(-1, 3, 3))
    a = R[:, :, 0]
    views = fibonacci_views(num_views, dtype=torch.float64)
    view = torch.argmax((-a) @ views.T, dim=1)
    R0 = viewpoint_to_matrix(a, torch.zeros(len(a), dtype=torch.float64))
    angle = angle_bin(R0, R[:, :, 1], num_angles)
    dgrid = grasp_depths(num_depths).to(torch.float64)
    depth = torch.argmin((torch.from_numpy(r[:, 3])[:, None] - dgrid[None]).abs(), dim=1)
    return LabelBins(
        centre=torch.from_numpy(r[:, 13:16]).float(),
        view=view,
        angle=angle,
        depth=depth,
        score=torch.from_numpy(r[:, 0]).float().clamp(max=1.0),
        width=torch.from_numpy(r[:, 1]).float(),
        approach=a.float(),
        closing=R[:, :, 1].float(),
    )
