"""Fitting detector grasps to the observed cloud: simbench's post-processing for parallel jaws.

A network proposes a grasp frame (centre ``t``, axes ``R``) and a depth; the 2F-85 then
closes its pads *symmetrically* about the centre, over the pad span
``x ∈ [depth − pad_length, depth]`` of the approach axis. Given the observed world cloud,
:func:`fit_grasps` turns each proposal into the grasp that gripper can execute:

1. **width** — the closing-axis span ``[y_lo, y_hi]`` of the cloud points in the closing
   region at full opening (:func:`~simbench.geometry.gripper.closing_extent`); with
   ``recentre`` the centre moves to ``t + ½(y_lo + y_hi)·y`` and the width is
   ``y_hi − y_lo + margin``, otherwise it is ``2·max(|y_lo|, |y_hi|) + margin``
   (:func:`~simbench.geometry.gripper.enclosing_widths`); clipped to the stroke, unchanged
   where no point lies between the pads. Off centre, the first pad to touch pushes the
   object or pinches its nearer side: a vessel's wall between a finger inside and one outside;
2. **depth** — with ``deepen_to``, each grasp tries ``deepen_to``, ``deepen_to − step``, …
   down to its own depth and takes the deepest at which its gripper is free (step 3): a pad
   reaching 1 cm past the first surface pinches only an object's top edge. With
   ``deepen_hole_share`` and the cloud's camera ``view``, a grasp where at least that share
   of the 31 × 31 pixels around its centre lacks depth
   (:func:`~simbench.geometry.depth_holes.local_hole_share`: glass) keeps its own depth: step
   3 cannot see the glass that a deeper finger would meet;
3. **collision** — the pre-shaped gripper, swept over the last 10 cm of the approach, must
   be free of the cloud and the table (:func:`~simbench.geometry.gripper.collision_free`);
4. **outline** — with ``oblique_score < 1``, a free grasp whose pad meets the object's outline
   outside the friction cone, ``φ > atan(friction)`` at either pad
   (:func:`~simbench.geometry.silhouette.outline_angles`: a pad closing on a chord of a
   round rim), has its ``score_factor`` multiplied by ``oblique_score``: it is tried only after
   the square ones;
5. **blind fingers** — with ``blind_score < 1`` and the cloud's camera ``view``, a free grasp
   whose swept fingers cross pixels without depth, more than ``blind_share`` of their volume
   (:func:`~simbench.geometry.depth_holes.finger_blind_share`), has its ``score_factor``
   multiplied by ``blind_score``: a finger there may land on glass that neither the filled
   cloud nor step 3 knows of (``results/blind/``);
6. **steep approach** — with ``steep_score < 1``, a free grasp whose approach is tilted more
   than ``steep_deg`` from straight down (``−x·ẑ < cos steep_deg``) has its ``score_factor``
   multiplied by ``steep_score``: a steep approach sweeps the fingers sideways through the
   clutter around the object (``results/locnet/``).

``widen`` lets a detector add its own width rule after step 1 (GA-Grasp's margin near
depth holes). Pure numpy/scipy; world frame throughout.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.api.grasps import GraspSet
from simbench.geometry.closing_points import ClosingPoints
from simbench.geometry.depth_holes import finger_blind_share, local_hole_share
from simbench.geometry.gripper import (
    DEFAULT_GEOMETRY,
    FREE,
    GripperGeometry,
    collision_points,
)
from simbench.geometry.pointcloud import depth_to_valid_points, estimate_table_height
from simbench.geometry.silhouette import outline_angles

__all__ = ["DepthView", "FitConfig", "FittedGrasps", "fit_grasps", "fit_graspset", "outline_factors"]

FloatArray = NDArray[np.float64]
Widen = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class FitConfig:
    """Steps of :func:`fit_grasps`; the defaults re-measure widths and check collisions only."""

    measure_width: bool = True   # step 1; False keeps the detector's widths
    width_margin: float = 0.02   # m added to a measured width (noisy depth, the unseen far side)
    recentre: bool = False       # step 1 moves the centre between the outermost points
    deepen_to: float = 0.0       # step 2's deepest depth (m); 0 turns it off
    deepen_step: float = 0.01    # step 2's decrement (m): GraspNet's depth bins
    deepen_hole_share: float | None = None  # step 2 skips grasps with this share of missing depth around them
    collision_check: bool = True  # step 3
    oblique_score: float = 1.0   # step 4's score factor; 1 turns it off
    friction: float = 0.5        # step 4's cone, tan φ ≤ friction (antipodal's default μ)
    outline_above: float = 0.02  # step 4's slab reaches this far above the pads (m)
    blind_score: float = 1.0     # step 5's score factor; 1 turns it off
    blind_share: float = 0.0     # step 5 applies above this share of the fingers' sweep
    steep_score: float = 1.0     # step 6's score factor; 1 turns it off
    steep_deg: float = 35.0      # step 6 applies to approaches tilted more than this
    geometry: GripperGeometry = DEFAULT_GEOMETRY

    def __post_init__(self) -> None:
        if self.width_margin < 0 or self.deepen_to < 0 or self.deepen_step <= 0:
            raise ValueError("need width_margin >= 0, deepen_to >= 0 and deepen_step > 0, got "
                             f"{self.width_margin}, {self.deepen_to}, {self.deepen_step}")
        if not 0 <= self.oblique_score <= 1 or self.friction <= 0 or self.outline_above < 0:
            raise ValueError("need 0 <= oblique_score <= 1, friction > 0 and outline_above >= 0, got "
                             f"{self.oblique_score}, {self.friction}, {self.outline_above}")
        if not 0 <= self.blind_score <= 1 or not 0 <= self.blind_share < 1:
            raise ValueError("need 0 <= blind_score <= 1 and 0 <= blind_share < 1, got "
                             f"{self.blind_score}, {self.blind_share}")
        if not 0 <= self.steep_score <= 1 or not 0 <= self.steep_deg <= 180:
            raise ValueError("need 0 <= steep_score <= 1 and 0 <= steep_deg <= 180, got "
                             f"{self.steep_score}, {self.steep_deg}")


@dataclass(frozen=True)
class DepthView:
    """The depth image the cloud came from, for step 5: valid-depth mask (H, W), K, world_T_cam."""

    valid: NDArray[np.bool_]
    K: FloatArray
    world_T_cam: FloatArray


@dataclass(frozen=True)
class FittedGrasps:
    """The fitted grasps, index-aligned with the input: world poses, depths, widths,
    ``free`` (False where no depth gave a free gripper: drop those) and ``score_factor``
    (step 4; multiply the scores by it)."""

    poses: FloatArray   # (N, 4, 4)
    depths: FloatArray  # (N,)
    widths: FloatArray  # (N,)
    free: NDArray[np.bool_]
    score_factor: FloatArray  # (N,) steps 4 and 5


def _distinct(*arrays: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Rows that are bitwise distinct over ``arrays`` (index-aligned along axis 0): their indices
    ``first`` and, for every row, the position of its copy in ``first``.

    Every step of the fit is a function of one grasp's own pose, depth and width, so equal rows
    are fitted once: a network that decodes several (angle, depth) cells at one seed proposes
    the same pose several times (GA-Grasp's 2048 candidates hold 540–1609 distinct poses on
    table4 frames), and at a common trial depth (step 2) their fits coincide.
    """
    n = len(arrays[0])
    if n == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    key = np.ascontiguousarray(np.concatenate([np.asarray(a, dtype=np.float64).reshape(n, -1)
                                               for a in arrays], axis=1))
    rows = key.view(np.dtype((np.void, key.shape[1] * key.itemsize))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    return first, inverse.reshape(-1)


def _measure(poses: FloatArray, depths: FloatArray, widths: FloatArray, ids: NDArray[np.intp],
             fit: _Fit) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Steps 1 and 3 at fixed depths: (moved poses, widths, free), once per distinct grasp;
    ``ids`` index each grasp's pose in ``fit.pads``."""
    first, inverse = _distinct(poses, depths, widths)
    p, w, ok = _measure_distinct(poses[first], depths[first], widths[first], ids[first], fit)
    return p[inverse], w[inverse], ok[inverse]


def _measure_distinct(poses: FloatArray, depths: FloatArray, widths: FloatArray, ids: NDArray[np.intp],
                      fit: _Fit) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """:func:`_measure` of grasps that are all distinct."""
    poses, widths = poses.copy(), widths.copy()
    cfg = fit.cfg
    g = cfg.geometry
    if fit.pads is not None:
        lo, hi = fit.pads.extent(ids, depths)
        if cfg.recentre:
            poses[:, :3, 3] += np.where(np.isfinite(lo), 0.5 * (lo + hi), 0.0)[:, None] * poses[:, :3, 1]
            w = np.minimum(hi - lo + cfg.width_margin, g.max_opening)
        else:
            w = np.minimum(2.0 * np.maximum(-lo, hi) + cfg.width_margin, g.max_opening)
        if fit.widen is not None:
            w = fit.widen(poses, depths, w)
        widths = np.where(np.isfinite(w), w, widths)
    if not cfg.collision_check:
        return poses, widths, np.ones(len(poses), dtype=bool)
    # The point that hit a pose at a deeper level most often hits it again: test it first.
    hit = collision_points(fit.cloud, poses, widths, depths, fit.table_z, geometry=g, tree=fit.tree,
                           hint=fit.last_hit[ids])
    fit.last_hit[ids[hit >= 0]] = hit[hit >= 0]
    return poses, widths, hit == FREE


@dataclass(frozen=True)
class _Fit:
    """What steps 1–3 read besides the grasps: the cloud, its tree, the table height, the
    config, the detector's ``widen`` rule, the step-1 point listing (None: no width step) and,
    per pose, the cloud point that last hit its gripper (−1: none yet)."""

    cloud: FloatArray
    tree: cKDTree
    table_z: float | None
    cfg: FitConfig
    widen: Widen | None
    pads: ClosingPoints | None
    last_hit: NDArray[np.intp]


def outline_factors(cloud: FloatArray, poses: FloatArray, widths: FloatArray, depths: FloatArray,
                    cfg: FitConfig, tree: cKDTree) -> FloatArray:
    """Step 4's factor of fitted grasps: ``oblique_score`` where a pad meets the outline
    outside the friction cone, 1 elsewhere (once per distinct grasp)."""
    first, inverse = _distinct(poses, widths, depths)
    phi = outline_angles(cloud, poses[first], widths[first], depths[first], cfg.outline_above,
                         cfg.geometry, tree)[inverse]
    oblique = np.nan_to_num(phi, nan=0.0).max(axis=1) > np.arctan(cfg.friction)
    return np.where(oblique, cfg.oblique_score, 1.0)


def fit_grasps(poses: FloatArray, depths: FloatArray, widths: FloatArray, cloud: FloatArray,
               table_z: float | None, cfg: FitConfig = FitConfig(), tree: cKDTree | None = None,
               widen: Widen | None = None, view: DepthView | None = None,
               outline: bool = True) -> FittedGrasps:
    """Fit world grasps ``poses`` (N, 4, 4) with ``depths``/``widths`` (N,) to the world
    ``cloud`` (M, 3) above ``table_z`` (None: no table test); steps in the module doc
    (step 2's ``deepen_hole_share`` and step 5 need ``view``).

    ``widen(poses, depths, widths) -> widths`` runs after each width measurement (NaN where
    no point lies between the pads). ``tree`` may pass a prebuilt ``cKDTree(cloud)``.
    ``outline=False`` leaves step 4 to the caller (:func:`outline_factors`, whose factor
    multiplies the others last): for grasps NMS will suppress it need not be computed.
    """
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4).copy()
    depths = np.asarray(depths, dtype=np.float64).reshape(-1).copy()
    widths = np.asarray(widths, dtype=np.float64).reshape(-1).copy()
    n = len(poses)
    free = np.zeros(n, dtype=bool)
    factor = np.ones(n)
    if n == 0:
        return FittedGrasps(poses, depths, widths, free, factor)
    cloud = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
    tree = tree if tree is not None else cKDTree(cloud)
    levels = np.arange(cfg.deepen_to, 0.0, -cfg.deepen_step) if cfg.deepen_to else np.zeros(0)
    # Step 1 lists each distinct pose's points once, however many depths step 2 tries.
    first, ids = _distinct(poses)
    pads = ClosingPoints(cloud, tree, poses[first], cfg.geometry) if cfg.measure_width else None
    fit = _Fit(cloud, tree, table_z, cfg, widen, pads, np.full(len(first), -1, dtype=np.intp))
    todo = np.ones(n, dtype=bool)
    deepen = np.ones(n, dtype=bool)
    if cfg.deepen_hole_share is not None and view is not None and levels.size:
        T = view.world_T_cam
        centres_cam = (poses[:, :3, 3] - T[:3, 3]) @ T[:3, :3]
        deepen = local_hole_share(view.valid, view.K, centres_cam) < cfg.deepen_hole_share
    for level in levels:
        i = np.flatnonzero(todo & deepen & (depths < level - 1e-6))
        if i.size == 0:
            continue
        deeper = np.full(i.size, level)
        p, w, ok = _measure(poses[i], deeper, widths[i], ids[i], fit)
        j = i[ok]
        poses[j], depths[j], widths[j], free[j] = p[ok], level, w[ok], True
        todo[j] = False
    i = np.flatnonzero(todo)
    poses[i], widths[i], free[i] = _measure(poses[i], depths[i], widths[i], ids[i], fit)
    if cfg.blind_score < 1 and view is not None:
        i = np.flatnonzero(free)
        share = finger_blind_share(view.valid, view.K, view.world_T_cam, poses[i], widths[i], depths[i],
                                   geometry=cfg.geometry)
        factor[i[share > cfg.blind_share]] *= cfg.blind_score
    if cfg.steep_score < 1:
        steep = -poses[:, 2, 0] < np.cos(np.radians(cfg.steep_deg))    # approach x vs world -z
        factor[free & steep] *= cfg.steep_score
    if outline and cfg.oblique_score < 1:
        i = np.flatnonzero(free)
        factor[i] *= outline_factors(cloud, poses[i], widths[i], depths[i], cfg, tree)
    return FittedGrasps(poses, depths, widths, free, factor)


def fit_graspset(grasps: GraspSet, depth: NDArray[np.floating], K: NDArray[np.floating],
                 world_T_cam: NDArray[np.floating], cfg: FitConfig = FitConfig(),
                 max_points: int = 40_000) -> GraspSet:
    """:func:`fit_grasps` for a camera-frame ``GraspSet`` on the observed ``depth`` image.

    The cloud is the valid depth pixels back-projected (every k-th, at most ``max_points``)
    into the world with ``world_T_cam``; the table height is estimated from it. Returns the
    free grasps in their input order, camera frame, with the fitted centres, widths and depths,
    and their scores times the factor of steps 4–6.
    """
    if len(grasps) == 0:
        return grasps
    T = np.asarray(world_T_cam, dtype=np.float64)
    d = np.asarray(depth, dtype=np.float64)
    pts = depth_to_valid_points(d, K)
    if len(pts) == 0:
        return GraspSet.empty()
    pts = pts[:: max(1, -(-len(pts) // max_points))]
    cloud = pts @ T[:3, :3].T + T[:3, 3]
    table_z = estimate_table_height(cloud[:, 2]) if cfg.collision_check else None
    # Only steps 2 (with deepen_hole_share) and 5 read the view; the valid mask is a pass over every pixel.
    view = (DepthView(np.isfinite(d) & (d > 0), np.asarray(K, dtype=np.float64), T)
            if cfg.blind_score < 1 or cfg.deepen_hole_share is not None else None)
    fit = fit_grasps(grasps.to_world(T), grasps.depths, grasps.widths, cloud, table_z, cfg, view=view)
    keep = np.flatnonzero(fit.free)
    t_cam = (fit.poses[keep, :3, 3] - T[:3, 3]) @ T[:3, :3]
    scores = grasps.scores[keep] * fit.score_factor[keep]
    return GraspSet.from_components(scores, fit.widths[keep], grasps.rotations[keep], t_cam,
                                    depths=fit.depths[keep], heights=grasps.heights[keep],
                                    object_ids=grasps.object_ids[keep])
