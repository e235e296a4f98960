"""Network input and training targets of GA-Grasp from one dataset view.

Pure functions of arrays (numpy in, torch out); no file access (see
:mod:`simbench.detectors.ga_grasp.data` for that).

Input (GA-Grasp §3.2; docs/references.md)
-----------------------------------------
* The **noisy** depth (``view["depth"]``, metres, 0 = invalid) is back-projected
  with ``K`` to camera-frame points ``p = z·K⁻¹[u, v, 1]ᵀ`` (OpenCV axes).
* ``num_points`` points (GA-Grasp §3.2: 20 000) are sampled uniformly without
  replacement (with replacement if the view has fewer valid pixels).
* Point features ``f = RGB/255 ⊕ normal ⊕ xyz`` (9 channels, GA-Grasp §3.2).  Normals
  are estimated from the noisy depth (``sensing.pointcloud.normals_from_depth``'s stencil), as the
  detector will at run time; pixels without a normal get 0.
* Voxelised at ``voxel_size`` = 5 mm (GA-Grasp §3.2) with per-voxel mean features
  (:func:`simbench.nn.sparse_tensor.voxelize`).  ``voxel_xyz`` is the mean
  xyz of a voxel's points, kept separately from the features so that a modality
  ablation that zeroes the xyz features still has the geometry for FPS/targets.
* Modality ablations (GA-Grasp Table 3): a dropped group (``rgb`` = channels 0–2,
  ``normal`` 3–5, ``depth`` = the xyz channels 6–8) is **zeroed** (the network
  keeps 9 input channels, so checkpoints stay shape-compatible).  The sparse
  structure itself always comes from depth.

Targets (the keys :func:`simbench.detectors.ga_grasp.losses.ga_grasp_loss` reads)
-----------------------------------------------------------------------
Labels are the view's GraspNet rows moved to the camera frame
(:func:`simbench.dataset.storage.view_labels`): ``t`` the grasp centre on the
object surface, ``R`` columns approach / closing / height, score ``1.1 − μ``.

* ``graspable`` (N_vox,): a voxel is graspable (1) iff a label centre with
  score > 0 lies within ``graspable_radius`` (default 1 cm, two voxels; our
  labels sit on a 15 mm grasp-point grid, docs/dataset.md, so a 1 cm ball around
  each of them covers the labelled surface without gaps) of the voxel's mean xyz.
  This stands in for GSNet's point graspness threshold (GA-Grasp §3.3 only says
  "graspable points").
* Per **seed** (computed at forward time, after FPS, by
  :class:`SeedTargeter`; GSNet ``process_grasp_labels``-style):
    - the labels whose centre lies within ``seed_radius`` (default 2 cm ≈ the
      15 mm label grid's half diagonal plus noise margin) of the seed;
    - each label is binned: **view** ``v`` = the Fibonacci view (the network's
      V views, in the camera frame as in GSNet) nearest to ``−a`` (the view point
      sits opposite the approach axis ``a = R[:, 0]``, grasp_head convention);
      **angle** ``θ`` from ``R = R(a, 0)·R_x(θ)`` (so ``R(a,0)ᵀR = R_x(θ)``),
      taken mod π (a parallel gripper is symmetric under θ → θ + π) and binned to
      the nearest of ``θ_k = k·π/A`` (cyclic); **depth** to the nearest of
      ``d_k = 0.01·(k + 1)`` m (GraspNet, clamped to the grid);
    - † **view spreading** (``view_spread_deg``, ``simbench train`` default 15°; 0 = GSNet's
      nearest view only): GraspNet labels each point at
      the network's own 300 views, ours at 24 approach views per point (docs/dataset.md),
      so nearest-view binning leaves ≥ 276 of the 300 views of every point unlabelled
      and the predicted view of most seeds holds no label at all (measured on a
      network trained with nearest-view targets for 5250 steps: 9 % of positive seeds).  A label is therefore also counted at
      every view within ``view_spread_deg`` of its approach, its angle re-measured in
      that view's frame (:func:`spread_to_views`) — the same grasp turned onto a nearby
      approach, which a 24-view sampling (≈ 41° apart) says nothing against;
    - ``view_landscape`` (M, V): for each view the number of distinct (angle,
      depth) cells holding a positive label, divided by the seed's maximum over
      views (GSNet normalises view graspness per point to [0, 1]); 0 everywhere
      for a seed with no label near it;
    - ``view_idx`` (M,): ``argmax_v`` of the landscape (the GT view the head is
      conditioned on in training, GA-Grasp §3.4 / GSNet);
    - ``grasp_score`` (M, A, D): at that view the highest label score in each
      (angle, depth) cell, 0 = no label; ``grasp_width`` (M, A, D) the mean width
      (m) of the labels attaining that score (0 where no label).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.geometry.pointcloud import normals_at_pixels
from simbench.nn.grasp_bins import LabelBins, angle_bin, bin_labels, fibonacci_views, viewpoint_to_matrix
from simbench.nn.sparse_tensor import SparseTensor, voxelize

__all__ = [
    "MODALITIES",
    "SeedTargeter",
    "backproject",
    "build_example",
    "build_input",
    "graspable_voxels",
    "parse_modalities",
]

# Feature groups of f = RGB ⊕ normal ⊕ xyz (GA-Grasp §3.2); "depth" names the xyz group.
MODALITIES: dict[str, slice] = {
    "rgb": slice(0, 3),
    "normal": slice(3, 6),
    "depth": slice(6, 9),
}


def parse_modalities(text: str | tuple[str, ...] | list[str]) -> tuple[str, ...]:
    """``"rgb,depth"`` → ``("rgb", "depth")`` (canonical order); raises ValueError."""
    items = [s.strip() for s in text.split(",")] if isinstance(text, str) else list(text)
    items = [s for s in items if s]
    bad = [s for s in items if s not in MODALITIES]
    if bad or not items:
        raise ValueError(
            f"--modalities must be a non-empty comma list of {', '.join(MODALITIES)}; got {text!r}"
        )
    return tuple(m for m in MODALITIES if m in items)


def backproject(
    depth: NDArray[np.floating], K: NDArray[np.floating]
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Camera-frame points (n, 3) of the valid (> 0, finite) depth pixels and their flat indices."""
    W = depth.shape[1]
    flat = np.asarray(depth, dtype=np.float64).reshape(-1)
    idx = np.flatnonzero(np.isfinite(flat) & (flat > 0))
    z = flat[idx]
    v, u = np.divmod(idx, W)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    x = (u - cx) * z / fx
    y = (v - cy) * z / fy
    return np.stack([x, y, z], axis=1).astype(np.float32), idx.astype(np.int64)


def graspable_voxels(
    voxel_xyz: NDArray[np.floating],
    centres: NDArray[np.floating],
    scores: NDArray[np.floating],
    radius: float = 0.01,
) -> NDArray[np.float32]:
    """1 where a label centre with score > 0 lies within ``radius`` of the voxel, else 0."""
    pos = np.asarray(centres)[np.asarray(scores) > 0]
    if len(pos) == 0 or len(voxel_xyz) == 0:
        return np.zeros(len(voxel_xyz), dtype=np.float32)
    d, _ = cKDTree(pos).query(np.asarray(voxel_xyz, dtype=np.float64), k=1)
    return (d <= radius).astype(np.float32)


def spread_to_views(lb: LabelBins, views: torch.Tensor, num_angles: int, spread_deg: float
                    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(label, view, angle) triples: each label at every view within ``spread_deg`` of its own.

    A label's approach ``a`` counts for view point ``u`` when ``∠(u, −a) ≤ spread_deg``
    (its own nearest view always); the in-plane angle is re-measured in that view's frame,
    ``θ = atan2(R₀[:, 2]·c, R₀[:, 1]·c) mod π`` with ``R₀ = R(−u, 0)`` and ``c`` the label's
    closing axis (the grasp turned onto the view's approach).  Sorted by label.
    """
    L = len(lb)
    own = torch.stack([torch.arange(L), lb.view, lb.angle], 1)
    if spread_deg <= 0 or L == 0:
        return own[:, 0], own[:, 1], own[:, 2]
    views = views.to(lb.approach)  # dtype and device
    cos = (-lb.approach) @ views.T  # (L, V)
    near = cos >= math.cos(math.radians(spread_deg))
    near[torch.arange(L), lb.view] = True
    li, vi = torch.nonzero(near, as_tuple=True)  # row-major: sorted by label
    R0 = viewpoint_to_matrix(-views[vi], torch.zeros(len(vi), dtype=views.dtype, device=views.device))
    return li, vi, angle_bin(R0, lb.closing[li], num_angles)


class SeedTargeter:
    """Per-seed targets for a batch, as the ``label_fn`` of :class:`GAGraspNet`.

    ``SeedTargeter(labels, V, A, D, seed_radius)(seed_xyz (B, M, 3), seed_idx)``
    returns ``view_landscape`` (B, M, V), ``view_idx`` (B, M), ``grasp_score`` and
    ``grasp_width`` (B, M, A, D) (module docstring).  ``labels`` is one
    :class:`LabelBins` per batch item.  Vectorised: one (M, L) distance matrix
    and a few scatter ops per item.
    """

    def __init__(
        self,
        labels: list[LabelBins],
        num_views: int,
        num_angles: int,
        num_depths: int,
        seed_radius: float = 0.02,
        view_spread_deg: float = 0.0,
    ) -> None:
        self.labels = labels
        self.V, self.A, self.D = num_views, num_angles, num_depths
        self.radius = seed_radius
        self.spread = float(view_spread_deg)
        self._views = fibonacci_views(num_views)

    def one(self, xyz: torch.Tensor, lb: LabelBins) -> dict[str, torch.Tensor]:
        """Targets of one item: ``xyz`` (M, 3) seed positions."""
        M, V, A, D = xyz.shape[0], self.V, self.A, self.D
        dev = xyz.device
        land = torch.zeros(M, V, device=dev)
        score = torch.zeros(M * A * D, device=dev)
        width = torch.zeros(M * A * D, device=dev)
        if len(lb) == 0:
            return {
                "view_landscape": land,
                "view_idx": torch.zeros(M, dtype=torch.int64, device=dev),
                "grasp_score": score.view(M, A, D),
                "grasp_width": width.view(M, A, D),
            }
        lb = lb.to(dev)
        near = torch.cdist(xyz.float(), lb.centre) <= self.radius  # (M, L)
        m, l = torch.nonzero(near, as_tuple=True)
        # Each near label once per view it is spread to (CSR join over the label-sorted triples).
        pl, pv, pa = (t.to(dev) for t in spread_to_views(lb, self._views, A, self.spread))
        count = torch.bincount(pl, minlength=len(lb))
        start = torch.cumsum(count, 0) - count
        rep = count[l]
        m = torch.repeat_interleave(m, rep)
        first = torch.repeat_interleave(start[l], rep)
        offset = torch.arange(len(m), device=dev) - torch.repeat_interleave(torch.cumsum(rep, 0) - rep, rep)
        p = first + offset
        l, view = pl[p], pv[p]
        cell = pa[p] * D + lb.depth[l]  # (P,) in [0, A·D)
        # Landscape: distinct positive (angle, depth) cells per (seed, view).
        key = (m * V + view) * (A * D) + cell
        uk = torch.unique(key)
        sv = torch.div(uk, A * D, rounding_mode="floor")
        land.view(-1).index_add_(0, sv, torch.ones(len(sv), device=dev))
        mx = land.max(dim=1, keepdim=True).values
        land = torch.where(mx > 0, land / mx.clamp_min(1.0), land)
        vidx = land.argmax(dim=1)
        # Score / width at the GT view.
        at = view == vidx[m]
        m2, l2, c2 = m[at], l[at], cell[at]
        flat = m2 * (A * D) + c2
        s = lb.score[l2]
        score.scatter_reduce_(0, flat, s, reduce="amax", include_self=True)
        best = s >= score[flat]
        wsum = torch.zeros_like(width).index_add_(0, flat[best], lb.width[l2][best])
        cnt = torch.zeros_like(width).index_add_(0, flat[best], torch.ones_like(s[best]))
        width = torch.where(cnt > 0, wsum / cnt.clamp_min(1.0), width)
        return {
            "view_landscape": land,
            "view_idx": vidx,
            "grasp_score": score.view(M, A, D),
            "grasp_width": width.view(M, A, D),
        }

    @torch.no_grad()
    def __call__(
        self, seed_xyz: torch.Tensor, seed_idx: torch.Tensor | None = None
    ) -> dict[str, torch.Tensor]:
        if seed_xyz.shape[0] != len(self.labels):
            raise ValueError("one LabelBins per batch item expected")
        per = [self.one(seed_xyz[b], self.labels[b]) for b in range(seed_xyz.shape[0])]
        return {k: torch.stack([p[k] for p in per]) for k in per[0]}


def build_input(
    rgb: NDArray[np.uint8],
    depth: NDArray[np.floating],
    K: NDArray[np.floating],
    num_points: int = 20000,
    voxel_size: float = 0.005,
    modalities: tuple[str, ...] = ("rgb", "depth", "normal"),
    rng: np.random.Generator | None = None,
) -> tuple[SparseTensor, torch.Tensor]:
    """The network input of one RGB-D frame (module docstring, "Input").

    Args:
        rgb: (H, W, 3) uint8; depth: (H, W) metres, **noisy**, 0 = invalid; K: (3, 3).
        rng: point-sampling generator (default seeded 0).

    Returns ``(x, voxel_xyz)``: the sparse tensor (batch column 0, 9 feature channels
    RGB ⊕ normal ⊕ xyz, dropped modalities zeroed) and each voxel's mean camera-frame xyz.
    Raises ValueError when the frame has no valid depth pixel.
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    depth = np.asarray(depth, dtype=np.float32)
    K = np.asarray(K, dtype=np.float64)
    pts, pix = backproject(depth, K)
    if len(pts) == 0:
        raise ValueError("view has no valid depth pixel")
    n = int(num_points)
    sel = rng.choice(len(pts), size=n, replace=len(pts) < n)
    pts, pix = pts[sel], pix[sel]
    colour = np.asarray(rgb).reshape(-1, 3)[pix].astype(np.float32) / 255.0
    # Normals from the NOISY depth, as a detector can compute them at run time (the
    # dataset's stored normals come from clean depth: privileged, and a train/test mismatch).
    # (normals_at_pixels = normals_from_depth's stencil at the sampled pixels only)
    w = depth.shape[1]
    nrm = normals_at_pixels(depth.astype(np.float64), K, pix // w, pix % w).astype(np.float32)
    feats = np.concatenate([colour, np.nan_to_num(nrm), pts], axis=1)
    for name, sl in MODALITIES.items():
        if name not in modalities:
            feats[:, sl] = 0.0  # Table 3 ablation: the group is zeroed
    # xyz rides along as 3 extra channels so the voxel mean position survives ablation.
    x, _ = voxelize(
        torch.from_numpy(pts), torch.from_numpy(np.concatenate([feats, pts], axis=1)), voxel_size
    )
    return SparseTensor(x.coords, x.feats[:, :9].contiguous(), 1), x.feats[:, 9:12].contiguous()


def build_example(
    view: dict[str, Any],
    labels_cam: NDArray[np.floating],
    num_points: int = 20000,
    voxel_size: float = 0.005,
    num_views: int = 300,
    num_angles: int = 12,
    num_depths: int = 4,
    modalities: tuple[str, ...] = ("rgb", "depth", "normal"),
    graspable_radius: float = 0.01,
    rng: np.random.Generator | None = None,
) -> dict[str, Any]:
    """Network input (:func:`build_input`) and voxel targets of one dataset view.

    Args:
        view: a decoded view (``simbench.dataset.storage.read_view``): ``depth``
            (H, W) metres (noisy), ``rgb`` (H, W, 3) uint8, ``K`` (3, 3).
        labels_cam: (L, 17) GraspNet rows in this view's camera frame.
        rng: point-sampling generator (default seeded 0).

    Returns a dict: ``coords`` (N_vox, 4) int64 (batch column 0), ``feats``
    (N_vox, 9) float32, ``voxel_xyz`` (N_vox, 3), ``graspable`` (N_vox,) float32,
    ``labels`` :class:`LabelBins`, ``num_points`` (points actually sampled).
    """
    x, vxyz = build_input(view["rgb"], view["depth"], view["K"], num_points, voxel_size,
                          modalities, rng)
    lab = np.asarray(labels_cam, dtype=np.float64).reshape(-1, 17)
    g = graspable_voxels(vxyz.numpy(), lab[:, 13:16], lab[:, 0], graspable_radius)
    return {
        "coords": x.coords,
        "feats": x.feats,
        "voxel_xyz": vxyz,
        "graspable": torch.from_numpy(g),
        "labels": bin_labels(lab, num_views, num_angles, num_depths),
        "num_points": int(num_points),
    }
