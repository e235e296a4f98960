"""GA-Grasp multi-task loss, eq. (1) of GA-Grasp §3.5 (docs/references.md).

    L = α L_gp + β L_v + γ (L_a + L_d + L_s) + λ L_w                      (1)

The paper fixes the loss *types* — BCEWithLogits for L_gp, CrossEntropy for L_a,
L_d, L_s, Smooth-L1 for L_v and L_w — but neither the weights nor the exact
targets.  Choices made here (documented deviations are marked †):

* ``L_gp`` — graspable-point loss, mean over the three pruning levels l (strides
  4, 2, 1) of ``BCEWithLogits(z_l, y_l)`` averaged over the level's voxels;
  ``y_l = max`` of the input-voxel labels inside each coarse voxel
  (:func:`simbench.detectors.ga_grasp.net.pool_labels`).
* ``L_v`` — view-wise graspable landscape: ``SmoothL1(ℓ_v, g_v)`` over all seeds
  and V views, ``g_v ∈ [0, 1]`` the GT view graspness (GSNet ``view_loss``).
* Let ``s ∈ R^{A×D}`` be the per-seed score logits (head channel 0), ``q ∈ [0, 1]^{A×D}``
  the GT scores (0 = no valid grasp), ``(a*, d*) = argmax q``, and P the seeds with
  ``max q > 0``:
    - ``L_a = CE(logsumexp_d s[:, d], a*)`` over P (angle classification,
      EconomicGrasp);
    - ``L_d = CE(s[a*, :], d*)`` over P (depth classification at the GT angle);
    - † with ``soft=True`` (what ``simbench train`` uses by default) the
      one-hot targets become distributions over the *positive* cells,
      ``p_a ∝ max_d q[a, d]`` and ``p_d ∝ q[a*, d]``, and CE is ``−Σ p log softmax``: our
      labels often hold several cells of equal score (μ = 0.1 on many angles of a box),
      and the one-hot target then names one of them by index order, which no network can
      predict.  The soft CE has a floor (the target's entropy), so its values are not
      comparable to the one-hot ones;
    - ``L_s = mean over all cells of −[q log σ(s) + (1 − q) log(1 − σ(s))]`` —
      † the two-class cross-entropy with soft targets q, because the paper's output
      holds one score per (angle, depth) (M × A × D × 2) rather than
      EconomicGrasp's score-bin logits.
* ``L_w = SmoothL1(w, 10·w_gt)`` on the cells with ``q > 0`` (GSNet: width in dm).
* Weights (the paper is silent; GSNet's values for the terms it shares): α = 10 (GSNet's
  graspness weight, the term L_gp replaces), β = 100 (GSNet view), γ = 1 (CE
  terms are O(1)), λ = 10 (GSNet width).

Targets dict keys: ``graspable`` (N,) labels of the stride-1 voxels of
``out["prune_coords"][2]`` (training mode: all input voxels); ``view_landscape``
(B, M, V); ``grasp_score`` (B, M, A, D); ``grasp_width`` (B, M, A, D) in metres.
Missing per-seed targets switch the corresponding terms off (0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F

from simbench.detectors.ga_grasp.net import pool_labels

__all__ = ["LossWeights", "ga_grasp_loss"]


@dataclass
class LossWeights:
    """Coefficients α, β, γ, λ of eq. (1) (see module docstring for their origin)."""

    alpha: float = 10.0
    beta: float = 100.0
    gamma: float = 1.0
    lam: float = 10.0


def _graspable_loss(out: dict[str, Any], labels: torch.Tensor) -> torch.Tensor:
    fine = out["prune_coords"][-1]
    if len(fine) != len(labels):
        raise ValueError(
            "graspable labels must match the stride-1 voxels (run in supervised mode)"
        )
    terms = []
    for z, coords, s in zip(
        out["prune_logits"], out["prune_coords"], out["prune_strides"]
    ):
        y = (
            labels.to(z.dtype)
            if s == 1
            else pool_labels(fine, labels.to(z.dtype), coords, s)
        )
        terms.append(F.binary_cross_entropy_with_logits(z, y))
    return torch.stack(terms).mean()


def ga_grasp_loss(
    out: dict[str, Any],
    targets: dict[str, torch.Tensor],
    weights: LossWeights | None = None,
    soft: bool = False,
) -> dict[str, torch.Tensor]:
    """Eq. (1). Returns ``{"loss", "L_gp", "L_v", "L_a", "L_d", "L_s", "L_w"}`` (scalars).

    ``soft``: angle/depth CE against the score-weighted positive cells (module docstring).
    """
    w = weights or LossWeights()
    zero = out["grasp_preds"].sum() * 0.0
    L_gp = (
        _graspable_loss(out, targets["graspable"]) if "graspable" in targets else zero
    )
    L_v = (
        F.smooth_l1_loss(
            out["view_logits"], targets["view_landscape"].to(out["view_logits"].dtype)
        )
        if "view_landscape" in targets
        else zero
    )
    L_a = L_d = L_s = L_w = zero
    if "grasp_score" in targets:
        preds = out["grasp_preds"]
        s, wp = preds[..., 0], preds[..., 1]  # (B, M, A, D)
        q = targets["grasp_score"].to(s.dtype)
        B, M, A, D = q.shape
        L_s = F.binary_cross_entropy_with_logits(s, q)
        flat_q = q.reshape(B * M, A * D)
        best = flat_q.argmax(-1)
        pos = flat_q.max(-1).values > 0
        if bool(pos.any()):
            sf = s.reshape(B * M, A, D)[pos]
            a_star, d_star = best[pos] // D, best[pos] % D
            rows = torch.arange(len(sf), device=sf.device)
            if soft:
                qp = q.reshape(B * M, A, D)[pos]
                qa, qd = qp.amax(-1), qp[rows, a_star]
                a_target, d_target = qa / qa.sum(-1, keepdim=True), qd / qd.sum(-1, keepdim=True)
            else:
                a_target, d_target = a_star, d_star
            L_a = F.cross_entropy(torch.logsumexp(sf, dim=-1), a_target)
            L_d = F.cross_entropy(sf[rows, a_star], d_target)
        if "grasp_width" in targets:
            m = q > 0
            if bool(m.any()):
                L_w = F.smooth_l1_loss(
                    wp[m], 10.0 * targets["grasp_width"].to(wp.dtype)[m]
                )
    loss = w.alpha * L_gp + w.beta * L_v + w.gamma * (L_a + L_d + L_s) + w.lam * L_w
    return {
        "loss": loss,
        "L_gp": L_gp,
        "L_v": L_v,
        "L_a": L_a,
        "L_d": L_d,
        "L_s": L_s,
        "L_w": L_w,
    }
