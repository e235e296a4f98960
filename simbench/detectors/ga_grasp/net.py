"""GA-Grasp detector network (GA-Grasp §3; docs/references.md) in pure PyTorch.

Pipeline (GA-Grasp Fig. 2 / §3.1):

1. **Modality-aware sparse tensor** (§3.2): the cloud (``num_points`` = 20 000
   sampled points) is voxelised at ``voxel_size`` = 5 mm with per-voxel mean
   features ``f = RGB ⊕ normal ⊕ xyz`` (9 channels, ``in_channels``); this is
   :func:`simbench.nn.sparse_tensor.voxelize`, done by the caller.
2. **Geometry-aware sparse U-Net** (§3.3): encoder channels 32/64/128/256,
   decoder 256/192/192/256, 1×1 convolutions on the skips, pruning layers
   with three-level supervision of graspable voxels (BCE).
3. **FPS** (§3.3, last paragraph) over the predicted graspable voxels to M seeds
   with ``(3 + C)``-dim features (xyz ⊕ U-Net feature).
4. **Grasp head** (§3.4): :mod:`simbench.detectors.ga_grasp.head`.

Architecture (tensor stride ``s`` in input voxels; ``w`` = width multiplier,
every channel count is ``max(8, round(w·c))``)::

    stem   s1 : SubConv3(9→32) BN ReLU, ResBlock(32)                      x0
    enc1   s2 : Conv3 stride 2 (32→32)  BN ReLU, ResBlock(32)             x1
    enc2   s4 : Conv3 stride 2 (32→64)  BN ReLU, ResBlock(64)             x2
    enc3   s8 : Conv3 stride 2 (64→128) BN ReLU, ResBlock(128)            x3
    enc4   s16: Conv3 stride 2 (128→256) BN ReLU, ResBlock(256)           x4
    dec1   s8 : ConvT2(256→256) ⊕ Lin1×1(x3:128→256) → SubConv3(512→256) BN ReLU, ResBlock
    dec2   s4 : ConvT2(256→192) ⊕ Lin1×1(x2: 64→192) → ...  → 192  → prune head 1
    dec3   s2 : ConvT2(192→192) ⊕ Lin1×1(x1: 32→192) → ...  → 192  → prune head 2
    dec4   s1 : ConvT2(192→256) ⊕ Lin1×1(x0: 32→256) → ...  → 256  → prune head 3

``ResBlock(c)``: ``y = ReLU(x + BN(SubConv3(ReLU(BN(SubConv3(x))))))`` (the
MinkUNet BasicBlock).  "4 levels" of the paper (Table 5: "4 layers") are the four
stride-2 encoder levels and the four up-sampling decoder levels.

Pruning (GA-Grasp §3.3 "pruning layers in the decoder remove background points while
preserving target graspable points"; the paper does not say *how*, we follow
MinkowskiEngine's generative/pruning U-Nets):

* each pruning head is ``SparseLinear(C_l → 1)``, a per-voxel graspable logit
  ``z_l``, at the decoder levels of strides 4, 2, 1 (the three finest; the
  stride-1 one is the final graspable-point prediction);
* **inference** (``graspable`` not given): after dec2 and dec3 the voxels with
  ``z_l <= 0`` are removed, and the next level only up-samples onto the fine
  skip voxels whose parent ``floor(c / 2)`` survived (so pruned regions never
  reach full resolution).  At stride 1 the voxels with ``z_3 > 0`` are the
  graspable points.  If a batch item would lose all voxels at a level, its
  ``min_keep`` highest-logit voxels are kept instead (a safeguard, e.g. for an
  untrained network);
* **training** (``graspable`` labels given, one per input voxel): nothing is
  pruned — every level is supervised on all its voxels, which keeps the BCE
  of all three levels well defined and the graph independent of the current
  predictions; the FPS candidates are then the *ground-truth* graspable voxels
  (teacher forcing, like GSNet's training-time graspness masking).

FPS: :func:`simbench.nn.sampling.farthest_point_sampling`, one vectorised (numpy) distance
update per selected seed.  With ``n < M`` candidates the n FPS indices are
repeated cyclically to M (GSNet pads the same way by resampling).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from simbench.detectors.ga_grasp.head import GraspHead
from simbench.nn.sampling import farthest_point_sampling
from simbench.nn.sparse_conv import (
    SparseBatchNorm,
    SparseConv3d,
    SparseConvTranspose3d,
    SparseLinear,
    SparseReLU,
)
from simbench.nn.sparse_tensor import SparseTensor, coord_hash

__all__ = [
    "GAGraspConfig",
    "GAGraspNet",
    "ResBlock",
    "pool_labels",
]


@dataclass
class GAGraspConfig:
    """Hyper-parameters of GA-Grasp (defaults: GA-Grasp §3.2–§3.4 and GSNet/EconomicGrasp).

    Attributes:
        width_multiplier: scales every channel count (1.0 = the paper's network).
        voxel_size: voxel edge in metres (GA-Grasp §3.2: 0.005).
        num_points: points sampled from the cloud before voxelisation (GA-Grasp: 20 000;
            used by the caller / data pipeline, not by the network).
        num_seeds: M seeds after FPS (GSNet/EconomicGrasp: 1024).
        num_views: V approach views (GraspNet/GSNet: 300).
        num_angles: A in-plane angles over [0, π) (GraspNet: 12).
        num_depths: D gripper depths (GraspNet: 4 → 0.01..0.04 m).
        in_channels: input feature channels (RGB ⊕ normal ⊕ xyz = 9).
        encoder_channels / decoder_channels: GA-Grasp §3.3.
        stem_channels: channels of the stride-1 stem (MinkUNet INIT_DIM = 32).
        min_keep: pruning safeguard (see module docstring).
        max_width: largest decoded gripper width (Robotiq 2F-85: 0.085 m).
        grasp_height: finger height written to the 17-column rows (GraspNet 0.02).
        grouping: the grasp head's seed grouping, ``"cylinder"`` (GSNet CloudCrop) or
            ``"none"`` (for checkpoints trained without grouping;
            :mod:`~simbench.detectors.ga_grasp.head`).
    """

    width_multiplier: float = 1.0
    voxel_size: float = 0.005
    num_points: int = 20000
    num_seeds: int = 1024
    num_views: int = 300
    num_angles: int = 12
    num_depths: int = 4
    in_channels: int = 9
    stem_channels: int = 32
    encoder_channels: tuple[int, int, int, int] = (32, 64, 128, 256)
    decoder_channels: tuple[int, int, int, int] = (256, 192, 192, 256)
    min_keep: int = 16
    max_width: float = 0.085
    grasp_height: float = 0.02
    grouping: str = "cylinder"

    def ch(self, c: int) -> int:
        """Channel count after the width multiplier: ``max(8, round(w·c))``."""
        return max(8, round(self.width_multiplier * c))


def _conv_bn_relu(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        SparseConv3d(cin, cout, kernel_size=3, stride=stride, bias=False),
        SparseBatchNorm(cout),
        SparseReLU(),
    )


class ResBlock(nn.Module):
    """MinkUNet BasicBlock ``y = ReLU(x + BN(Conv(ReLU(BN(Conv(x))))))`` (submanifold 3×3×3)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv1 = SparseConv3d(channels, channels, 3, bias=False)
        self.bn1 = SparseBatchNorm(channels)
        self.conv2 = SparseConv3d(channels, channels, 3, bias=False)
        self.bn2 = SparseBatchNorm(channels)

    def forward(self, x: SparseTensor) -> SparseTensor:
        h = torch.relu(self.bn1(self.conv1(x)).feats)
        h = self.bn2(self.conv2(x.replace_feats(h))).feats
        return x.replace_feats(torch.relu(h + x.feats))


class _DecoderLevel(nn.Module):
    """Up-sample (ConvT 2×2×2 stride 2), 1×1 skip projection, concat, fuse, ResBlock."""

    def __init__(self, cin: int, cskip: int, cout: int) -> None:
        super().__init__()
        self.up = SparseConvTranspose3d(cin, cout, kernel_size=2, stride=2, bias=False)
        self.up_bn = SparseBatchNorm(cout)
        self.skip = SparseLinear(cskip, cout)  # GA-Grasp §3.3: 1×1 conv on the skip
        self.fuse = _conv_bn_relu(2 * cout, cout)
        self.block = ResBlock(cout)

    def forward(self, x: SparseTensor, skip: SparseTensor) -> SparseTensor:
        up = self.up_bn(self.up(x, skip))
        h = torch.cat([torch.relu(up.feats), self.skip(skip).feats], dim=1)
        return self.block(self.fuse(skip.replace_feats(h)))


def pool_labels(
    fine_coords: torch.Tensor,
    fine_labels: torch.Tensor,
    coarse_coords: torch.Tensor,
    stride: int,
) -> torch.Tensor:
    """Labels of coarse voxels: ``y_c = max{y_f : floor(c_f / stride) = c_c}`` (0 if none).

    ``fine_coords`` are stride-1 ``[b, x, y, z]`` rows with labels ``fine_labels``
    (N,) in [0, 1]; ``coarse_coords`` are rows at tensor stride ``stride``.  A coarse
    voxel is graspable when any input voxel inside it is (the supervision of the
    pruning heads at strides 4 and 2).
    """
    c = fine_coords.clone()
    c[:, 1:] = torch.div(c[:, 1:], stride, rounding_mode="floor")
    fk = coord_hash(c)
    ck = coord_hash(coarse_coords)
    order = torch.argsort(ck)
    sk = ck[order]
    pos = torch.searchsorted(sk, fk).clamp(max=max(len(sk) - 1, 0))
    hit = sk[pos] == fk if len(sk) else torch.zeros_like(fk, dtype=torch.bool)
    out = fine_labels.new_zeros(len(ck))
    idx = order[pos[hit]]
    out.scatter_reduce_(
        0, idx, fine_labels[hit].to(out.dtype), reduce="amax", include_self=True
    )
    return out


class GAGraspNet(nn.Module):
    """GA-Grasp: sparse U-Net with graspable-voxel pruning, FPS seeds and grasp head.

    ``forward(x, graspable=None, label_fn=None, voxel_xyz=None)``:

    Args:
        x: stride-1 :class:`SparseTensor` of voxel features (``in_channels``).
        graspable: optional (N,) labels in {0, 1} for the voxels of ``x``
            (training: no pruning, FPS over the labelled voxels).
        label_fn: optional callable ``(seed_xyz (B, M, 3), seed_batch_voxel_index
            (B, M)) -> dict`` computing per-seed targets (``view_idx`` (B, M) or
            ``view_landscape`` (B, M, V), ``grasp_score``, ``grasp_width``); if it
            returns a view index (or a landscape, whose argmax is taken) the head
            uses that GT view (GA-Grasp §3.4 / GSNet training).  Returned dict is kept
            in ``out["seed_targets"]``.
        voxel_xyz: optional (N, 3) xyz per voxel (e.g. ``feats[:, 6:9]``, the
            mean of its points); default the voxel centres ``(c + ½)·voxel_size``.

    Returns a dict with ``prune_logits`` (list of 3 (N_l,) tensors, strides 4/2/1),
    ``prune_coords`` (their (N_l, 4) coords), ``prune_strides`` [4, 2, 1],
    ``voxel_feats`` (N_1, C) and ``voxel_coords`` of the final level,
    ``graspable_mask`` (N_1,) bool (FPS candidates), ``seed_index`` (B, M) into the
    final level, ``seed_xyz`` (B, M, 3), ``seed_feats`` (B, M, C + 3) and the
    grasp-head outputs (``view_logits`` (B, M, V), ``view_idx`` (B, M),
    ``grasp_preds`` (B, M, A, D, 2)).
    """

    def __init__(self, cfg: GAGraspConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg = cfg or GAGraspConfig()
        e = [cfg.ch(c) for c in cfg.encoder_channels]
        d = [cfg.ch(c) for c in cfg.decoder_channels]
        c0 = cfg.ch(cfg.stem_channels)
        self.stem = nn.Sequential(_conv_bn_relu(cfg.in_channels, c0), ResBlock(c0))
        ins = [c0] + e[:-1]
        self.encoder = nn.ModuleList(
            nn.Sequential(_conv_bn_relu(ins[i], e[i], stride=2), ResBlock(e[i]))
            for i in range(4)
        )
        skips = [e[2], e[1], e[0], c0]  # x3, x2, x1, x0
        dins = [e[3]] + d[:-1]
        self.decoder = nn.ModuleList(
            _DecoderLevel(dins[i], skips[i], d[i]) for i in range(4)
        )
        # Pruning heads on dec2, dec3, dec4 (strides 4, 2, 1): GA-Grasp §3.3's three-level
        # supervision.
        self.prune_heads = nn.ModuleList(SparseLinear(d[i], 1) for i in (1, 2, 3))
        self.feat_dim = d[3]
        self.head = GraspHead(
            self.feat_dim + 3, cfg.num_views, cfg.num_angles, cfg.num_depths,
            grouping=cfg.grouping,
        )

    # ------------------------------------------------------------------ pruning
    def _keep_mask(self, logits: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
        keep = logits > 0
        for b in torch.unique(batch).tolist():
            sel = batch == b
            if not bool(keep[sel].any()):
                ids = torch.nonzero(sel).squeeze(1)
                top = torch.topk(logits[ids], min(self.cfg.min_keep, len(ids))).indices
                keep[ids[top]] = True
        return keep

    @staticmethod
    def _restrict(skip: SparseTensor, parent: SparseTensor) -> SparseTensor:
        """Skip voxels whose parent ``floor(c / 2)`` is among ``parent``'s (kept) voxels."""
        c = skip.coords.clone()
        c[:, 1:] = torch.div(c[:, 1:], 2, rounding_mode="floor")
        pk = torch.sort(parent.keys()).values
        ck = coord_hash(c)
        pos = torch.searchsorted(pk, ck).clamp(max=len(pk) - 1)
        m = pk[pos] == ck
        return SparseTensor(skip.coords[m], skip.feats[m], skip.stride)

    @staticmethod
    def _subset(x: SparseTensor, mask: torch.Tensor) -> SparseTensor:
        return SparseTensor(x.coords[mask], x.feats[mask], x.stride)

    # ------------------------------------------------------------------ forward
    def forward(
        self,
        x: SparseTensor,
        graspable: torch.Tensor | None = None,
        label_fn: Callable[[torch.Tensor, torch.Tensor], dict[str, torch.Tensor]]
        | None = None,
        voxel_xyz: torch.Tensor | None = None,
    ) -> dict[str, Any]:
        cfg = self.cfg
        supervised = graspable is not None
        x0 = self.stem(x)
        feats = [x0]
        h = x0
        for enc in self.encoder:
            h = enc(h)
            feats.append(h)
        x0, x1, x2, x3, x4 = feats
        skips = [x3, x2, x1, x0]
        prune_logits: list[torch.Tensor] = []
        prune_coords: list[torch.Tensor] = []
        h = x4
        final_keep: torch.Tensor | None = None
        for li, dec in enumerate(self.decoder):
            skip = skips[li]
            if not supervised and li >= 2:
                # Inference pruning: only up-sample onto children of surviving voxels.
                skip = self._restrict(skip, h)
            h = dec(h, skip)
            if li >= 1:
                z = self.prune_heads[li - 1](h).feats.squeeze(1)
                prune_logits.append(z)
                prune_coords.append(h.coords)
                if not supervised:
                    keep = self._keep_mask(z.detach(), h.coords[:, 0])
                    if li < 3:
                        h = self._subset(h, keep)
                    else:
                        final_keep = keep
        # ------------------------------------------------------------- seeds (FPS)
        vox_coords = h.coords
        if voxel_xyz is not None and supervised:
            xyz_all = voxel_xyz
        elif voxel_xyz is not None:
            xyz_all = self._gather_xyz(x, voxel_xyz, vox_coords)
        else:
            xyz_all = (vox_coords[:, 1:].to(h.feats.dtype) + 0.5) * cfg.voxel_size
        if supervised:
            cand = graspable > 0.5
        else:
            assert final_keep is not None
            cand = final_keep
        batch = vox_coords[:, 0]
        seed_index = []
        for b in torch.unique(batch).tolist():
            in_b = batch == b
            ids = torch.nonzero(in_b & cand).squeeze(1)
            if len(ids) == 0:  # no graspable voxel in this item: sample all its voxels
                ids = torch.nonzero(in_b).squeeze(1)
            seed_index.append(ids[farthest_point_sampling(xyz_all[ids], cfg.num_seeds)])
        seed_idx = torch.stack(seed_index)  # (B, M)
        seed_xyz = xyz_all[seed_idx]
        # Seed feature: (3 + C) = xyz ⊕ U-Net embedding (GA-Grasp §3.3).
        seed_feats = torch.cat([seed_xyz, h.feats[seed_idx]], dim=-1)
        seed_targets: dict[str, torch.Tensor] = {}
        gt_view = None
        if label_fn is not None:
            seed_targets = label_fn(seed_xyz.detach(), seed_idx)
            if "view_idx" in seed_targets:
                gt_view = seed_targets["view_idx"]
            elif "view_landscape" in seed_targets:
                gt_view = seed_targets["view_landscape"].argmax(-1)
        head_out = self.head(seed_feats, view_idx=gt_view)
        out: dict[str, Any] = {
            "prune_logits": prune_logits,
            "prune_coords": prune_coords,
            "prune_strides": [4, 2, 1],
            "voxel_feats": h.feats,
            "voxel_coords": vox_coords,
            "graspable_mask": cand,
            "seed_index": seed_idx,
            "seed_xyz": seed_xyz,
            "seed_feats": seed_feats,
            "seed_targets": seed_targets,
        }
        out.update(head_out)
        return out

    @staticmethod
    def _gather_xyz(
        x: SparseTensor, voxel_xyz: torch.Tensor, coords: torch.Tensor
    ) -> torch.Tensor:
        """xyz of (a pruned subset of) the input voxels, by coordinate lookup."""
        order = torch.argsort(x.keys())
        sk = x.keys()[order]
        pos = torch.searchsorted(sk, coord_hash(coords))
        return voxel_xyz[order[pos]]

    def num_parameters(self) -> int:
        """Number of trainable parameters."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)
