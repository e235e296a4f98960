"""HUDR (Yin et al.): segmentation → DBSCAN → consistency check → RANSAC top plane → grasp.

Yin et al., "RGB-D-Based Robotic Grasping in Fusion Application Environments", Appl. Sci.
2022, 12, 7573. Per frame (RGB, depth, K and the camera pose only; never ``obs.privileged``):

1. instance segmentation: :func:`simbench.detectors.hudr.segmentation.segment`, a classical stand-in
   for UOIS (no UOIS weights exist offline), which also fits the table plane;
2. per instance, its points above the table (eq. 1 back-projection) except those at depth
   jumps (flying pixels), voxel-downsampled to 3 mm, DBSCAN (``eps`` 10 mm, ``min_pts`` 10;
   the paper gives no values) and the consistency check (:func:`simbench.detectors.hudr.planes.consistent_cluster`): one dominant
   cluster is kept, an inconsistent instance is split into its clusters;
3. per cluster, the top plane by RANSAC (n = 3, k = 1000, t = 3 mm; Algorithm 2), its
   corner rectangle and the paper's ``V = V_ab × V_ac``, θ, W
   (:mod:`simbench.detectors.hudr.grasp_from_plane`), then 2F-85 candidates
   (:mod:`simbench.detectors.hudr.candidates`). A plane tilted more than 5° also gives the
   same candidates turned about their closing axis to straight down
   (:func:`~simbench.detectors.hudr.grasp_from_plane.toward_vertical`, ``fallback_tilt_deg``),
   scored × ``fallback_score`` (0.5), so they are tried only when the arm cannot reach the
   plane's normal (ours: the harness ends an episode when no grasp is reachable, and a glass
   top plane fitted to a few depth readings tilts up to 45°; ``results/hudr/``);
4. :func:`simbench.geometry.gripper.collision_free` against the observed cloud, the glass
   instances' stand-in columns (:mod:`simbench.detectors.hudr.glass`) and the table; grasp NMS
   3 cm / 30° (GraspNet-1Billion); the ``top_k`` best.

The paper's five-frame intersection pool needs several frames of a static scene; the
harness gives one frame per attempt, so it is left out.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from simbench.api.config import option, resolve_config
from simbench.api.detector import Detector, Observation
from simbench.api.grasps import GraspSet
from simbench.api.registry import register
from simbench.detectors.hudr.candidates import Candidates, plane_candidates
from simbench.detectors.hudr.glass import glass_columns
from simbench.detectors.hudr.grasp_from_plane import (
    MAX_TILT_DEG,
    corner_grasp,
    plane_rectangle,
    top_plane,
    toward_vertical,
)
from simbench.detectors.hudr.planes import consistent_cluster, dbscan
from simbench.detectors.hudr.segmentation import Segmentation, SegmenterConfig, segment
from simbench.geometry.antipodal import grasp_nms, to_camera_graspset
from simbench.geometry.gripper import DEFAULT_GEOMETRY, GripperGeometry, collision_free
from simbench.geometry.pointcloud import voxel_downsample

__all__ = ["HUDRConfig", "HUDRDetector", "StageCounts"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HUDRConfig:
    """Options of :class:`HUDRDetector` (``hudr[key=value;...]``)."""

    eps: float = option(0.010, "DBSCAN neighbourhood radius of an instance's points (m)")
    min_pts: int = option(10, "DBSCAN core-point neighbour count")
    voxel: float = option(0.003, "voxel size of an instance's cloud before clustering (m)")
    min_cluster: int = option(30, "fewest points of a cluster that is planned on")
    top_k: int = option(50, "grasps returned, best first")
    glass_max_tilt_deg: float = option(45.0, "most tilt from the table normal of a glass instance's top plane (deg; opaque: 45)")
    fallback_tilt_deg: float | None = option(0.0, "also propose each tilted plane's grasps turned to this tilt from vertical (deg; None: off)")
    fallback_score: float = option(0.5, "score factor of those turned grasps")
    seed: int = option(0, "RANSAC seed until the first reset")
    segmenter: SegmenterConfig = option(SegmenterConfig(), "the classical instance segmenter")
    geometry: GripperGeometry = option(DEFAULT_GEOMETRY, "finger and palm geometry of the 2F-85")


@dataclass(frozen=True)
class StageCounts:
    """How far each instance of the last frame got through the pipeline, ``(M,)`` per field.

    ``points`` above-table points (step 2), ``clusters`` clusters planned on (after DBSCAN and
    the consistency check), ``planes`` of those with a top plane (step 3), ``candidates``
    2F-85 candidates, ``free`` of those collision-free, ``kept`` grasps in the output (step 4).
    An instance that gives no grasp stops at the first zero.
    """

    points: NDArray[np.int64]
    clusters: NDArray[np.int64]
    planes: NDArray[np.int64]
    candidates: NDArray[np.int64]
    free: NDArray[np.int64]
    kept: NDArray[np.int64]

    @staticmethod
    def zeros(m: int) -> StageCounts:
        return StageCounts(*(np.zeros(m, dtype=np.int64) for _ in range(6)))


@register("hudr")
class HUDRDetector(Detector):
    """Yin et al.'s HUDR pipeline with a classical segmenter (no learning, no weights)."""

    Config = HUDRConfig

    def __init__(self, config: HUDRConfig | None = None, **options: Any) -> None:
        self.config = cfg = resolve_config(HUDRConfig, config, options, "hudr")
        eps, min_pts, voxel, min_cluster, top_k = cfg.eps, cfg.min_pts, cfg.voxel, cfg.min_cluster, cfg.top_k
        seed, segmenter, geometry = cfg.seed, cfg.segmenter, cfg.geometry
        self.eps = eps
        self.min_pts = min_pts
        self.voxel = voxel
        self.min_cluster = min_cluster
        self.top_k = top_k
        self.glass_max_tilt_deg = cfg.glass_max_tilt_deg
        self.segmenter = segmenter
        self.geometry = geometry
        self.last_segmentation: Segmentation | None = None
        self.last_stages: StageCounts | None = None  # diagnostics of the last detect()
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Re-seed RANSAC (table and top planes)."""
        self._rng = np.random.default_rng(seed)

    def detect(self, obs: Observation) -> GraspSet:
        seg = segment(obs.rgb, obs.depth, np.asarray(obs.K, dtype=np.float64), self._rng,
                      self.segmenter)
        self.last_segmentation, self.last_stages = None, None
        if seg is None:
            return GraspSet.empty()
        self.last_segmentation = seg
        self.last_stages = st = StageCounts.zeros(seg.n_instances)
        up, d = seg.table_normal, seg.table_offset
        # Points above the table, without the depth-jump pixels (flying pixels,
        # docs/conventions.md).
        above = (seg.heights > self.segmenter.min_height) & (obs.depth > 0) & ~seg.depth_edges
        K = np.asarray(obs.K, dtype=np.float64)
        columns, _ = glass_columns(seg, K, above)
        parts: list[Candidates] = []
        owner: list[int] = []  # instance of each part
        for i in range(seg.n_instances):
            mine = (seg.labels == i) & above
            st.points[i] = int(mine.sum())
            clusters = self._clusters(seg.points[mine])
            st.clusters[i] = len(clusters)
            for cluster in clusters:
                plane = top_plane(cluster, up, self._rng,
                                  max_tilt_deg=self.glass_max_tilt_deg if seg.glass[i] else MAX_TILT_DEG)
                if plane is None:
                    continue
                st.planes[i] += 1
                pg = corner_grasp(plane_rectangle(cluster, plane), away=-up)
                support = plane.inliers.size / len(cluster)
                parts.append(plane_candidates(pg, cluster, support, up, d, self.geometry))
                owner.append(i)
                turned = (toward_vertical(pg, up, self.config.fallback_tilt_deg)
                          if self.config.fallback_tilt_deg is not None else None)
                if turned is not None:
                    c = plane_candidates(turned, cluster, support, up, d, self.geometry)
                    parts.append(replace(c, score=c.score * self.config.fallback_score))
                    owner.append(i)
        C = Candidates.concat(parts)
        instance = np.repeat(np.asarray(owner, dtype=np.int64), [len(p.score) for p in parts])
        np.add.at(st.candidates, instance, 1)
        if len(C.score) == 0:
            return GraspSet.empty()
        T = np.asarray(obs.world_T_cam, dtype=np.float64)
        R_w = np.einsum("ij,njk->nik", T[:3, :3], C.R)
        t_w = C.t @ T[:3, :3].T + T[:3, 3]
        free, sel = self._filter(T, R_w, t_w, np.vstack([seg.points[above], columns]), seg, C)
        np.add.at(st.free, instance[free], 1)
        np.add.at(st.kept, instance[sel], 1)
        if sel.size == 0:
            return GraspSet.empty()
        return to_camera_graspset(T, R_w[sel], t_w[sel], C.score[sel], C.width[sel], C.depth[sel], -1,
                                  self.geometry.pad_width)

    def _clusters(self, pts: FloatArray) -> list[FloatArray]:
        """DBSCAN + consistency check on one instance's points (camera frame)."""
        if len(pts) < self.min_cluster:
            return []
        pts = pts[voxel_downsample(pts, self.voxel)]
        labels = dbscan(pts, self.eps, self.min_pts)
        _, clusters = consistent_cluster(labels, self.min_cluster)
        return [pts[c] for c in clusters]

    def _filter(self, T: FloatArray, R_w: FloatArray, t_w: FloatArray, scene: FloatArray,
                seg: Segmentation, C: Candidates) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Collision check of the world-frame candidates ``R_w``, ``t_w`` against ``scene``
        (camera frame) and the table, then grasp NMS: (the free candidates, the kept ones
        best first)."""
        none = np.zeros(0, dtype=np.intp)
        if len(scene) == 0:
            return none, none
        scene = scene[voxel_downsample(scene, 0.004)] @ T[:3, :3].T + T[:3, 3]
        # Flying pixels at depth edges have few neighbours (the rule simbench antipodal uses).
        dense = cKDTree(scene).query_ball_point(scene, 0.01, return_length=True) >= 5
        scene = scene[dense]
        if len(scene) == 0:
            return none, none
        # The table is horizontal in the world (docs/conventions.md): its height is the world z
        # of the foot of the perpendicular from the camera, −d·n in the camera frame.
        table_world = T[:3, :3] @ (-seg.table_offset * seg.table_normal) + T[:3, 3]
        poses = np.tile(np.eye(4), (len(C.score), 1, 1))
        poses[:, :3, :3], poses[:, :3, 3] = R_w, t_w
        free = collision_free(scene, poses, C.width, C.depth, float(table_world[2]),
                              geometry=self.geometry)
        k = np.flatnonzero(free)
        if k.size == 0:
            return k, k
        return k, k[grasp_nms(R_w[k], t_w[k], C.score[k], 0.03, 30.0, self.top_k)]
