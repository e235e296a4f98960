"""GA-Grasp grasp head (GA-Grasp §3.4) and decoding to GraspNet 17-column rows.

GA-Grasp §3.4 (docs/references.md): "we apply the MLP to the sampled seed points to generate
two outputs: M × C residual features for grasp generation and M × V vectors for view-wise
graspable landscapes ... the output size is M × (A × D × 2)" (score, width).

What is implemented (simplifications documented):

* **View-wise graspable landscape** (GSNet ApproachNet): a shared MLP
  ``C_in → C → C + V``; the first C channels are a residual ``r`` added to the
  seed feature, the last V channels are the landscape logits ``ℓ_v`` (regressed
  to the GT view graspness with smooth-L1, GA-Grasp §3.5).
* **View selection**: training uses the ground-truth view ``v*`` when given;
  inference ``v̂ = argmax_v ℓ_v`` (GSNet).
* **Grasp prediction**: an MLP on ``[f + r] ⊕ E(u_v̂) ⊕ g`` where ``E`` is a
  linear embedding of the chosen view direction ``u_v̂`` (3 → C) and ``g`` the
  **cylinder-grouped** feature (``grouping="cylinder"``, GSNet's CloudCrop, its
  sizes): the ``nsample`` = 16 nearest seeds, their offsets expressed in the chosen
  view's gripper frame ``R(−u, 0)ᵀ(p_j − p_i)`` (approach, closing, height) and kept
  when inside the cylinder of radius 5 cm along the approach from −2 to +4 cm
  (others replaced by the seed itself, as GSNet's ball query pads), a shared MLP on
  ``offset/radius ⊕ f_j`` and a max over the group.  Grouping among the M seeds, not
  all points, is what GSNet does too.  Without it (``grouping="none"``, for checkpoints
  trained without grouping) the head must read the in-plane angle from one seed's feature; the
  grouped offsets show the local shape in the frame the angle is measured in.
  EconomicGrasp's focal representation module is not implemented.  Output (B, M, A, D, 2):
  channel 0 a score logit ``s`` (score = σ(s) ∈ [0, 1]), channel 1 the width in
  decimetres (GSNet convention: target ``10·w``).

Views (GraspNet ``generate_views``): Fibonacci sphere of V points
``z_i = (2i + 1)/V − 1``, ``x_i = √(1 − z_i²) cos(2π i φ)``,
``y_i = √(1 − z_i²) sin(2π i φ)``, ``φ = (√5 − 1)/2``.  As in GSNet the view
point ``u_v`` is where the camera of that view sits; the gripper approaches along
``a = −u_v``.

Rotation (graspnetAPI ``batch_viewpoint_params_to_matrix(−u, θ)``): with
``x = a/‖a‖``, ``y = (−a_y, a_x, 0)/‖·‖`` (``(0, 1, 0)`` if ``a ∥ z``), ``z = x × y``,
``R = [x y z] · R_x(θ)``, ``R_x(θ) = [[1, 0, 0], [0, cos θ, −sin θ], [0, sin θ, cos θ]]``.
Columns of R are approach, closing and height axes (simbench ``grasps`` layout).
In-plane angles ``θ_a = a·π/A``, depths ``d_k = 0.01·(k + 1)`` m (GraspNet).
"""

from __future__ import annotations

import torch
from torch import nn

from simbench.nn.grasp_bins import fibonacci_views, grasp_angles, grasp_depths, viewpoint_to_matrix

__all__ = [
    "CylinderGroup",
    "GraspHead",
    "decode_grasps",
]


def _mlp(cin: int, hidden: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(cin, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, cout)
    )


class CylinderGroup(nn.Module):
    """GSNet CloudCrop among the seeds, in each seed's chosen gripper frame (module docstring).

    ``forward(xyz (B, M, 3), feats (B, M, C), R (B, M, 3, 3))`` → (B, M, C_out).
    """

    def __init__(self, cin: int, cout: int, nsample: int = 16, radius: float = 0.05,
                 hmin: float = -0.02, hmax: float = 0.04) -> None:
        super().__init__()
        self.nsample, self.radius, self.hmin, self.hmax = nsample, radius, hmin, hmax
        self.mlp = nn.Sequential(nn.Linear(3 + cin, cout), nn.ReLU(inplace=True),
                                 nn.Linear(cout, cout), nn.ReLU(inplace=True))

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor, R: torch.Tensor) -> torch.Tensor:
        B, M, C = feats.shape
        k = min(self.nsample, M)
        idx = torch.cdist(xyz, xyz).topk(k, dim=-1, largest=False).indices  # (B, M, k), self first
        bi = torch.arange(B, device=xyz.device)[:, None, None]
        rel = xyz[bi, idx] - xyz.unsqueeze(2)  # (B, M, k, 3) world offsets
        loc = torch.einsum("bmij,bmki->bmkj", R, rel)  # Rᵀ·rel: (approach, closing, height)
        inside = ((loc[..., 1:] ** 2).sum(-1) <= self.radius**2) & (loc[..., 0] >= self.hmin) & (
            loc[..., 0] <= self.hmax)
        loc = torch.where(inside.unsqueeze(-1), loc, torch.zeros_like(loc))
        nf = torch.where(inside.unsqueeze(-1), feats[bi, idx], feats.unsqueeze(2).expand(B, M, k, C))
        return self.mlp(torch.cat([loc / self.radius, nf], dim=-1)).amax(dim=2)


class GraspHead(nn.Module):
    """View landscape + per-(angle, depth) score/width head (GA-Grasp §3.4).

    ``forward(seed_feats (B, M, C_in), view_idx=None)`` (``seed_feats[..., :3]`` = the
    seeds' xyz, as :class:`~simbench.detectors.ga_grasp.net.GAGraspNet` builds them) returns ``view_logits``
    (B, M, V), ``view_idx`` (B, M) (the GT one when given, else the argmax),
    ``view_dirs`` (B, M, 3) the chosen view points and ``grasp_preds``
    (B, M, A, D, 2).
    """

    def __init__(
        self,
        in_channels: int,
        num_views: int,
        num_angles: int,
        num_depths: int,
        hidden: int | None = None,
        grouping: str = "cylinder",
    ) -> None:
        super().__init__()
        if grouping not in ("cylinder", "none"):
            raise ValueError(f"grouping must be 'cylinder' or 'none', got {grouping!r}")
        c = hidden or max(32, in_channels - 3)
        self.num_views, self.num_angles, self.num_depths = (
            num_views,
            num_angles,
            num_depths,
        )
        self.inp = nn.Linear(in_channels, c)
        # residual C ⊕ V landscape logits (GSNet ApproachNet)
        self.approach = _mlp(c, c, c + num_views)
        self.view_embed = nn.Linear(3, c)
        self.group = CylinderGroup(c, c) if grouping == "cylinder" else None
        self.grasp = nn.Sequential(
            nn.Linear((3 if self.group is not None else 2) * c, c),
            nn.ReLU(inplace=True),
            nn.Linear(c, c),
            nn.ReLU(inplace=True),
            nn.Linear(c, num_angles * num_depths * 2),
        )
        self.register_buffer("views", fibonacci_views(num_views), persistent=False)
        self.hidden = c

    def grasp_features(self, f: torch.Tensor, view_dirs: torch.Tensor, xyz: torch.Tensor) -> torch.Tensor:
        """Per-seed grasp feature ``[f ⊕ E(u_v) ⊕ g]`` (``g``: cylinder grouping; module doc)."""
        parts = [f, self.view_embed(view_dirs)]
        if self.group is not None:
            R = viewpoint_to_matrix(-view_dirs, torch.zeros_like(view_dirs[..., 0]))
            parts.append(self.group(xyz, f, R))
        return torch.cat(parts, dim=-1)

    def forward(
        self, seed_feats: torch.Tensor, view_idx: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        B, M, _ = seed_feats.shape
        f = torch.relu(self.inp(seed_feats))
        a = self.approach(f)
        res, view_logits = a[..., : self.hidden], a[..., self.hidden :]
        f = f + res
        if view_idx is None:
            view_idx = view_logits.detach().argmax(dim=-1)
        view_dirs = self.views[view_idx]  # (B, M, 3)
        g = self.grasp(self.grasp_features(f, view_dirs, seed_feats[..., :3]))
        preds = g.view(B, M, self.num_angles, self.num_depths, 2)
        return {
            "view_logits": view_logits,
            "view_idx": view_idx,
            "view_dirs": view_dirs,
            "grasp_preds": preds,
        }


@torch.no_grad()
def decode_grasps(
    out: dict[str, torch.Tensor],
    max_width: float = 0.085,
    height: float = 0.02,
    per_seed: int = 1,
) -> list[torch.Tensor]:
    """Decode head outputs into GraspNet 17-column rows, one (M·per_seed, 17) tensor per item.

    For each seed m with chosen view u (approach ``a = −u``) the ``per_seed``
    best (angle, depth) cells by score are emitted as
    ``[σ(s), clamp(w/10, 0, max_width), height, d_k, R(a, θ_a) row-major, t = seed xyz, −1]``.
    """
    preds = out["grasp_preds"].float()
    B, M, A, D, _ = preds.shape
    score = torch.sigmoid(preds[..., 0]).reshape(B, M, A * D)
    width = (preds[..., 1] / 10.0).clamp(0.0, max_width).reshape(B, M, A * D)
    k = min(per_seed, A * D)
    top_s, top_i = torch.topk(score, k, dim=-1)  # (B, M, k)
    top_w = torch.gather(width, -1, top_i)
    ai, di = top_i // D, top_i % D
    angles = grasp_angles(A).to(preds.device)[ai]
    depths = grasp_depths(D).to(preds.device)[di]
    approach = -out["view_dirs"].float().unsqueeze(2).expand(B, M, k, 3)
    R = viewpoint_to_matrix(approach, angles)  # (B, M, k, 3, 3)
    t = out["seed_xyz"].float().unsqueeze(2).expand(B, M, k, 3)
    rows = torch.cat(
        [
            top_s.unsqueeze(-1),
            top_w.unsqueeze(-1),
            torch.full_like(top_s, height).unsqueeze(-1),
            depths.unsqueeze(-1),
            R.reshape(B, M, k, 9),
            t,
            torch.full_like(top_s, -1.0).unsqueeze(-1),
        ],
        dim=-1,
    )
    return [rows[b].reshape(M * k, 17) for b in range(B)]
