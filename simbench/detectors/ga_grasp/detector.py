"""GA-Grasp: the geometry-aware sparse U-Net detector with the shipped weights.

Per frame (GA-Grasp §3, inference; docs/references.md):

1. the **noisy** depth is back-projected; ``num_points`` (20 000) points are sampled with the
   ``reset`` seed and voxelised at 5 mm with RGB ⊕ normal ⊕ xyz features
   (:func:`simbench.detectors.ga_grasp.targets.build_input`, the same code the training used), after
   the holes where ≥ ``input_fill_min_share`` (30 %) of the 31 × 31 pixels around lack depth
   — blotchy glass, not an opaque edge's thin stereo shadow — are filled up to
   ``input_fill_px`` (15) pixels from their rim
   (:func:`simbench.geometry.depth_holes.fill_dense_holes`; the shipped network was trained
   without it: an inference-time step, ``input_fill_px=0`` turns it off);
2. the network (:class:`simbench.detectors.ga_grasp.net.GAGraspNet`) prunes to predicted
   graspable voxels, samples M seeds by FPS, picks each seed's best approach view and
   scores A angles × D depths; :func:`~simbench.detectors.ga_grasp.head.decode_grasps` turns
   the ``per_seed`` (4) best cells of each seed into GraspNet rows (camera frame);
3. the ``candidates`` (2048) best-scored grasps go on; the observed cloud for steps 4–5 is
   the depth with its holes filled up to ``fill_holes_px`` (15) pixels deep from their
   nearest rim (:func:`simbench.geometry.depth_holes.fill_holes`: missing depth — a third of
   a glass object's pixels — is treated as possible matter, not free space), thinned to
   ≤ ``cloud_points`` (40 000; ``cloud="voxels"`` uses the network's ~10 k voxels instead);
4. steps 4–5 are simbench's grasp fit (:mod:`simbench.geometry.grasp_fit`), post-processing
   steps, not the paper's. With ``width="cloud"`` (default) each grasp's width is
   re-measured on that cloud: with ``recentre`` (default) its centre moves midway between
   the outermost points its pads will meet and the width is their span, otherwise the
   symmetric opening that encloses them; plus ``width_margin`` (2 cm), plus ``hole_margin``
   (2 cm) more where filled-in points lie between the pads and at least ``hole_density``
   (15 %) of the 31 × 31 pixels around the grasp centre lack depth
   (:func:`simbench.geometry.depth_holes.local_hole_share`: failed depth on a surface, as on
   glass, not an opaque edge's thin stereo shadow; the unseen object may be wider than its
   filled front). The shipped width head has not learned more than the mean width (model
   card); ``width="net"`` keeps the network's widths. With ``deepen_to`` (4 cm, the deepest
   of the network's depth bins) each grasp takes the deepest depth from there down to its
   own, in 1 cm steps, at which step 5 passes: the closed loop showed the network's 1–2 cm
   grasps pinching objects' top edges (results/ga_grasp/README.md, *Closed loop*);
   ``deepen_hole_share`` (off) exempts grasps where that share of the pixels around them
   lacks depth: at 0.15 glass success fell 12.5 points (same README, *Deepening near holes*);
5. grasps whose pre-shaped gripper would hit the cloud or the table are removed
   (:func:`simbench.geometry.gripper.collision_free`, the check GSNet's inference does with its
   model-free collision detector, Fang et al. 2020);
6. the contact-outline test (the grasp fit's step 4, :mod:`simbench.geometry.silhouette`): a
   grasp whose pad meets the object's outline more than ``atan(friction)`` (μ = 0.5) from
   square has its score multiplied by ``oblique_score`` (0.5), so it is tried after the square
   ones: a pad closing on a chord of a round rim squeezes the object out
   (``results/outline/``);
7. the blind-finger test (the grasp fit's step 5,
   :func:`simbench.geometry.depth_holes.finger_blind_share`): a grasp whose swept fingers
   cross pixels without depth, more than ``blind_share`` (0) of their volume, has its score
   multiplied by ``blind_score``; off (1) by default: at 0.5 glass collisions halved in the
   closed loop but slips rose more (``results/blind/``);
8. grasp NMS 3 cm / 30° (GraspNet-1Billion), top ``top_k``. Step 6's factor is computed only
   for the grasps NMS reaches unsuppressed (:func:`simbench.geometry.antipodal.lazy_grasp_nms`:
   the same grasps as computing it for all, at less than half its cost). ``repeat_score``
   (off) first multiplies the score of grasps NMS would merge with the last call's best:
   at 0.5 glass success moved −3.9 [−9.0, +0.1] points (results/ga_grasp/README.md).

The step-3/4 width and hole settings were chosen on training scenes 101–110 (2 views each,
`simbench eval-ap --split train --max-scenes 10 --max-views 2`), never on the test split;
``recentre`` and ``deepen_to`` in the closed loop, on table4 7 × 2 (the test scenes' seeds are
the benchmark's own: results/ga_grasp/README.md); step 6's μ and factor were fixed beforehand
(antipodal's μ) and only switched on by the closed loop, checked on seed 1.

Weights: ``simbench/policies/ga_grasp/model.pt`` (``simbench train ga_grasp``; model card beside it),
or ``weights=PATH``. Only RGB, depth, K and the camera pose are read — never ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from scipy.spatial import cKDTree

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.api.weights import policy_path
from simbench.detectors.ga_grasp.head import decode_grasps
from simbench.detectors.ga_grasp.net import GAGraspConfig, GAGraspNet
from simbench.detectors.ga_grasp.targets import build_input
from simbench.detectors.ga_grasp.train import config_from_dict
from simbench.geometry.antipodal import grasp_nms, lazy_grasp_nms, rotation_angle
from simbench.geometry.depth_holes import fill_dense_holes, fill_holes, hole_share_map, local_hole_share
from simbench.geometry.grasp_fit import DepthView, FitConfig, fit_grasps, outline_factors
from simbench.geometry.gripper import DEFAULT_GEOMETRY, enclosing_widths
from simbench.geometry.pointcloud import depth_to_valid_points, estimate_table_height
from simbench.nn.threads import torch_threads

__all__ = ["GAGraspDetector", "GAGraspDetectorConfig", "load_model"]


def load_model(path: str | Path, device: str = "cpu") -> tuple[GAGraspNet, tuple[str, ...]]:
    """The network of a ``model.pt`` (eval mode, float32) and the modalities it was trained on."""
    blob = torch.load(Path(path), map_location=device, weights_only=False)
    cfg: GAGraspConfig = config_from_dict(blob["config"])
    net = GAGraspNet(cfg)
    # Shipped weights may be stored in float16 to fit the size budget; compute in float32.
    state = {k: (v.float() if v.is_floating_point() else v) for k, v in blob["model"].items()}
    net.load_state_dict(state)
    return net.to(device).eval(), tuple(blob.get("modalities", ("rgb", "depth", "normal")))


@dataclass(frozen=True)
class GAGraspDetectorConfig:
    """Options of :class:`GAGraspDetector` (``ga_grasp[key=value;...]``); steps as in the module doc."""

    weights: str | None = option(None, "model.pt to load (default simbench/policies/ga_grasp/model.pt)")
    per_seed: int = option(4, "best (angle, depth) cells decoded per seed (step 2)")
    top_k: int = option(100, "grasps returned after NMS (step 8)")
    min_score: float = option(0.0, "grasps scoring at or below this are dropped")
    collision_check: bool = option(True, "remove grasps whose gripper hits the cloud or table (step 5)")
    threads: int | None = option(None, "torch threads inside detect (None or 0: unchanged)")
    seed: int = option(0, "point-sampler seed until the first reset")
    width: Literal["cloud", "net"] = option("cloud", "re-measure widths on the cloud, or keep the network's (step 4)")
    width_margin: float = option(0.02, "added to a cloud-measured width (m)")
    cloud: Literal["full", "voxels"] = option("full", "cloud of steps 4-5: filled depth, or the network's voxels")
    cloud_points: int = option(40000, "most points of the full cloud")
    candidates: int = option(2048, "best-scored grasps kept for steps 4-6")
    fill_holes_px: int = option(15, "depth holes filled up to this many pixels deep for steps 4-5")
    hole_margin: float = option(0.02, "extra width where filled points lie between the pads (m)")
    hole_density: float = option(0.15, "share of missing depth around a grasp that adds hole_margin")
    input_fill_px: int = option(15, "network-input hole filling depth in pixels (0: off)")
    input_fill_min_share: float = option(0.3, "share of missing depth around a hole that fills it")
    recentre: bool = option(True, "move each grasp midway between the points its pads will meet (step 4)")
    deepen_to: float = option(0.04, "try each grasp this deep first, then 1 cm shallower down to its own depth (m; 0: off)")
    deepen_hole_share: float | None = option(None, "grasps with this share of missing depth around them keep their own depth (None: deepen all)")
    friction: float = option(0.5, "friction coefficient of the contact-outline test (step 6)")
    oblique_score: float = option(0.5, "score factor of grasps whose pad meets the outline outside the friction cone (step 6; 1: off)")
    outline_above: float = option(0.02, "step 6 reads the outline from the pads' reach plus this much above it (m)")
    blind_score: float = option(1.0, "score factor of grasps whose swept fingers cross pixels without depth (step 7; 1: off)")
    blind_share: float = option(0.0, "share of the swept fingers' volume without depth above which step 7 applies")
    repeat_score: float = option(1.0, "score factor of grasps NMS would merge with the last call's best grasp (step 8; 1: off)")


@register("ga_grasp")
class GAGraspDetector(Detector):
    """GA-Grasp: RGB + depth + normal sparse U-Net, trained on simbench data."""

    Config = GAGraspDetectorConfig

    def __init__(self, config: GAGraspDetectorConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(GAGraspDetectorConfig, config, options, "ga_grasp")
        weights, per_seed, top_k, min_score = cfg.weights, cfg.per_seed, cfg.top_k, cfg.min_score
        collision_check, threads, seed, width = cfg.collision_check, cfg.threads, cfg.seed, cfg.width
        width_margin, cloud, cloud_points, candidates = cfg.width_margin, cfg.cloud, cfg.cloud_points, cfg.candidates
        fill_holes_px, hole_margin, hole_density = cfg.fill_holes_px, cfg.hole_margin, cfg.hole_density
        input_fill_px, input_fill_min_share = cfg.input_fill_px, cfg.input_fill_min_share
        self.fit = FitConfig(measure_width=width == "cloud", width_margin=width_margin, recentre=cfg.recentre,
                             deepen_to=cfg.deepen_to, deepen_hole_share=cfg.deepen_hole_share,
                             collision_check=collision_check,
                             oblique_score=cfg.oblique_score, friction=cfg.friction,
                             outline_above=cfg.outline_above, blind_score=cfg.blind_score,
                             blind_share=cfg.blind_share)
        if width not in ("cloud", "net"):
            raise ValueError(f"width must be 'cloud' or 'net', got {width!r}")
        if cloud not in ("full", "voxels"):
            raise ValueError(f"cloud must be 'full' or 'voxels', got {cloud!r}")
        self.weights = Path(weights) if weights is not None else policy_path("ga_grasp")
        self.net, self.modalities = load_model(self.weights)
        self.cfg = self.net.cfg
        self.per_seed = per_seed
        self.top_k = top_k
        self.min_score = min_score
        self.threads = threads
        self.cloud, self.cloud_points = cloud, cloud_points
        self.candidates = candidates
        if fill_holes_px < 0 or hole_margin < 0 or not 0 <= hole_density <= 1:
            raise ValueError("need fill_holes_px >= 0, hole_margin >= 0 and 0 <= hole_density <= 1, "
                             f"got {fill_holes_px}, {hole_margin}, {hole_density}")
        self.fill_holes_px, self.hole_margin = fill_holes_px, hole_margin
        self.hole_density = hole_density
        if input_fill_px < 0 or not 0 <= input_fill_min_share <= 1:
            raise ValueError("need input_fill_px >= 0 and 0 <= input_fill_min_share <= 1, got "
                             f"{input_fill_px}, {input_fill_min_share}")
        self.input_fill_px, self.input_fill_min_share = input_fill_px, input_fill_min_share
        if not 0 <= cfg.repeat_score <= 1:
            raise ValueError(f"need 0 <= repeat_score <= 1, got {cfg.repeat_score}")
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Re-seed the point sampler (one stream per episode) and forget the last best grasp."""
        self._rng = np.random.default_rng(seed)
        self._last: tuple[np.ndarray, np.ndarray] | None = None   # world (R, t) of the last call's best

    def _check_cloud(self, seen: np.ndarray, valid: np.ndarray, K: np.ndarray,
                     voxel_xyz: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
        """Camera-frame cloud for the width step and the collision check, and which of its
        points were filled in (not measured).

        ``cloud="full"``: ``seen``, the depth with holes up to ``fill_holes_px`` deep filled
        from their nearest rim (:func:`simbench.geometry.depth_holes.fill_holes`), thinned by
        a stride to at most ``cloud_points``; ``"voxels"``: the network's 5 mm voxels (~10 k
        points).
        """
        if self.cloud == "voxels":
            pts = voxel_xyz.double().numpy()
            return pts, np.zeros(len(pts), dtype=bool)
        stride = max(1, -(-int((seen > 0).sum()) // self.cloud_points))
        return depth_to_valid_points(seen, K)[::stride], ~valid[seen > 0][::stride]

    def detect(self, obs: Observation) -> GraspSet:
        depth = np.asarray(obs.depth, dtype=np.float32)
        valid = np.isfinite(depth) & (depth > 0)
        if valid.sum() < 50:
            return GraspSet.empty()
        depth = np.where(valid, depth, 0.0).astype(np.float32)
        # One hole filling serves the check cloud and (same depth limit, the default) the input.
        seen = fill_holes(depth, self.fill_holes_px) if self.fill_holes_px else depth
        net_depth = depth
        if self.input_fill_px:
            net_depth = fill_dense_holes(depth, self.input_fill_px, self.input_fill_min_share,
                                         filled=seen if self.input_fill_px == self.fill_holes_px else None)
        x, voxel_xyz = build_input(obs.rgb, net_depth, obs.K, self.cfg.num_points, self.cfg.voxel_size,
                                   self.modalities, self._rng)
        with torch_threads(self.threads), torch.no_grad():
            out = self.net(x, voxel_xyz=voxel_xyz)
        rows = decode_grasps(out, self.cfg.max_width, self.cfg.grasp_height, self.per_seed)[0]
        rows = rows.double().numpy()
        rows = rows[np.isfinite(rows).all(axis=1) & (rows[:, 0] > self.min_score)]
        if len(rows) == 0:
            return GraspSet.empty()
        # Only the best-scored candidates go on to the (per-grasp) width and collision steps:
        # the output is at most top_k after NMS anyway, and these steps dominate the CPU time.
        rows = rows[np.argsort(-rows[:, 0], kind="stable")[: self.candidates]]
        cloud_cam, inferred = self._check_cloud(seen, valid, obs.K, voxel_xyz)
        # One set of world-frame grasp poses, one world cloud and one k-d tree serve both the
        # width step and the collision check (both are frame-invariant point-in-box queries).
        T = np.asarray(obs.world_T_cam, dtype=np.float64)
        R_w = np.einsum("ij,njk->nik", T[:3, :3], rows[:, 4:13].reshape(-1, 3, 3))
        t_w = rows[:, 13:16] @ T[:3, :3].T + T[:3, 3]
        poses = np.tile(np.eye(4), (len(rows), 1, 1))
        poses[:, :3, :3], poses[:, :3, 3] = R_w, t_w
        cloud = cloud_cam @ T[:3, :3].T + T[:3, 3]
        tree = cKDTree(cloud)
        table_z = estimate_table_height(cloud[:, 2]) if self.fit.collision_check else None
        holes = cloud[inferred] if self.hole_margin and inferred.any() else None
        # Built once per frame: the fit calls widen once per depth level it tries.
        hole_tree = cKDTree(holes) if holes is not None else None
        share = hole_share_map(valid) if holes is not None and self.hole_density else None

        def widen(P: np.ndarray, d: np.ndarray, w: np.ndarray) -> np.ndarray:
            """Step 4's hole margin: grasps whose closing region holds filled-in points (glass,
            most often) where enough of the depth around their centre is missing."""
            if holes is None:
                return w
            near_hole = np.isfinite(enclosing_widths(holes, P, d, tree=hole_tree))
            if self.hole_density:
                centres = (P[:, :3, 3] - T[:3, 3]) @ T[:3, :3]
                near_hole &= local_hole_share(valid, obs.K, centres, share=share) >= self.hole_density
            return np.where(near_hole, np.minimum(w + self.hole_margin, DEFAULT_GEOMETRY.max_opening), w)

        view = DepthView(valid, np.asarray(obs.K, dtype=np.float64), T)
        # Step 6's outline factor (≤ 1) is computed only for the grasps NMS reaches unsuppressed.
        fit = fit_grasps(poses, rows[:, 3], rows[:, 1], cloud, table_z, self.fit, tree, widen, view,
                         outline=False)
        keep = np.flatnonzero(fit.free)
        if keep.size == 0:
            return GraspSet.empty()

        # A grasp NMS would merge with the last call's best is most likely the one the arm just
        # tried; its object is still there, so that try failed (repeat_score).
        factor = fit.score_factor[keep]
        if self._last is not None and self.config.repeat_score < 1:
            R_last, t_last = self._last
            again = ((np.linalg.norm(fit.poses[keep, :3, 3] - t_last, axis=1) < 0.03)
                     & (rotation_angle(R_last[None], R_w[keep]) < np.deg2rad(30.0)))
            factor = np.where(again, factor * self.config.repeat_score, factor)

        def scored(j: np.ndarray) -> np.ndarray:
            k = keep[j]
            outline = outline_factors(cloud, fit.poses[k], fit.widths[k], fit.depths[k], self.fit, tree)
            return rows[k, 0] * (factor[j] * outline)

        bound = rows[keep, 0] * factor
        if self.fit.oblique_score < 1:
            nms, rows[keep, 0] = lazy_grasp_nms(R_w[keep], fit.poses[keep, :3, 3], bound, scored, 0.03, 30.0,
                                                self.top_k)
        else:
            rows[keep, 0] = bound
            nms = grasp_nms(R_w[keep], fit.poses[keep, :3, 3], bound, 0.03, 30.0, self.top_k)
        sel = keep[nms]
        self._last = (R_w[sel[0]].copy(), fit.poses[sel[0], :3, 3].copy())
        rows[:, 1], rows[:, 3] = fit.widths, fit.depths
        moved = np.flatnonzero(np.any(fit.poses[:, :3, 3] != poses[:, :3, 3], axis=1))
        rows[moved, 13:16] = (fit.poses[moved, :3, 3] - T[:3, 3]) @ T[:3, :3]
        out_rows = rows[sel]
        # Re-orthonormalise (float32 network output) so GraspSet.validate always passes.
        u, _, vt = np.linalg.svd(out_rows[:, 4:13].reshape(-1, 3, 3))
        return GraspSet.from_components(out_rows[:, 0], out_rows[:, 1], u @ vt, out_rows[:, 13:16],
                                        depths=out_rows[:, 3], heights=out_rows[:, 2],
                                        object_ids=-1)
