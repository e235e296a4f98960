"""GraspNet-style AP of a detector on a simbench dataset (GraspNet-1Billion, Fang et al. 2020;
docs/evaluation.md).

Per view, from the detector's camera-frame grasps (widths clipped to [0, 85 mm]):

1. to the world frame; every grasp is assigned to the object whose scene sample is nearest
   its centre;
2. greedy grasp NMS in score order: a grasp is dropped when a kept one lies within 3 cm and
   30° (finger-swap symmetric); of the survivors at most ``per_object`` (10) per object are
   taken, best first, until ``top_k`` (50) are taken (GraspNet: NMS, ≤ 10 per object, top 50);
3. each taken grasp fails when the AP gripper collides with the scene (object samples,
   table plane) or holds no sample between its pads
   (:class:`~simbench.dataset.protocol.SceneGeometry`); otherwise it succeeds at friction μ
   when it is in force closure on its object at μ (:mod:`force_closure`), for
   μ ∈ {0.2, 0.4, …, 1.2};
4. precision@k = successes among the first k / k, for k = 1..50 (k counts even where fewer
   than k grasps were taken: too few grasps cost precision), per μ.

``AP_μ`` = precision@k averaged over k; ``AP`` = averaged over k and μ; a track's numbers
are the means over its views, in percent. Detectors: any registered name (privileged ones get
the view's ground truth), plus two references: ``labels`` (the view's ground-truth labels,
score 1.1 − μ) and ``random`` (uniform random grasps on the observed depth points).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GraspSet
from simbench.dataset.force_closure import force_closure_mu
from simbench.dataset.protocol import AP_GEOMETRY, SceneGeometry
from simbench.dataset.scene_labels import rows_to_poses
from simbench.dataset.storage import read_view, scene_dir, view_labels, view_path
from simbench.geometry.antipodal import rotation_angle
from simbench.geometry.pointcloud import pixels_to_points

__all__ = ["AP_MUS", "TrackAP", "evaluate_dataset", "evaluate_grasps", "format_table", "taken_grasps",
           "precision_curve", "random_grasps"]

FloatArray = NDArray[np.float64]
AP_MUS = np.round(np.arange(1, 7) * 0.2, 1)      # 0.2 … 1.2
REFERENCE_DETECTORS = ("labels", "random")


def select_grasps(rows_world: FloatArray, owner: NDArray[np.int64], top_k: int = 50,
                  per_object: int = 10, dist: float = 0.03, angle_deg: float = 30.0
                  ) -> NDArray[np.intp]:
    """Indices of the grasps taken by step 2 (NMS, per-object cap, top-k), best first."""
    order = np.argsort(-rows_world[:, 0], kind="stable")
    R = rows_world[:, 4:13].reshape(-1, 3, 3)
    t = rows_world[:, 13:16]
    kept: list[int] = []
    taken: list[int] = []
    count: dict[int, int] = {}
    lim = np.deg2rad(angle_deg)
    for i in order:
        if kept:
            k = np.asarray(kept)
            near = k[np.linalg.norm(t[k] - t[i], axis=1) < dist]
            if near.size and np.any(rotation_angle(R[i][None], R[near]) < lim):
                continue
        kept.append(int(i))
        o = int(owner[i])
        if per_object <= 0 or count.get(o, 0) < per_object:
            count[o] = count.get(o, 0) + 1
            taken.append(int(i))
            if len(taken) >= top_k:
                break
    return np.asarray(taken, dtype=np.intp)


def taken_grasps(geo: SceneGeometry, grasps: GraspSet, world_T_cam: FloatArray, top_k: int = 50,
                 per_object: int = 10, width_margin: float = 0.0) -> tuple[FloatArray, NDArray[np.int64]]:
    """The grasps the protocol scores: world-frame rows ``(k, 17)`` and their owners ``(k,)``.

    Widths get ``width_margin`` (clipped to the stroke), each grasp's owner is the nearest
    true object, and :func:`select_grasps` takes ≤ ``top_k`` (≤ ``per_object`` per owner).
    """
    a = np.array(grasps.array, dtype=np.float64)
    if len(a) == 0:
        return a.reshape(0, 17), np.zeros(0, dtype=np.int64)
    a[:, 1] = np.clip(a[:, 1] + width_margin, 0.0, AP_GEOMETRY.max_opening)
    world = grasps.to_world(world_T_cam)
    a[:, 4:13] = world[:, :3, :3].reshape(-1, 9)
    a[:, 13:16] = world[:, :3, 3]
    owner = geo.nearest_object(a[:, 13:16])
    take = select_grasps(a, owner, top_k, per_object)
    return a[take], owner[take]


def evaluate_grasps(geo: SceneGeometry, grasps: GraspSet, world_T_cam: FloatArray,
                    top_k: int = 50, per_object: int = 10, mus: FloatArray = AP_MUS,
                    width_margin: float = 0.0) -> tuple[NDArray[np.bool_], dict[str, int]]:
    """(k, len(mus)) success of the taken grasps (k ≤ top_k) and failure counts.

    ``width_margin`` is added to every width before clipping (0 = GraspNet: the width is the
    opening the fingers start from).
    """
    rows, owner = taken_grasps(geo, grasps, world_T_cam, top_k, per_object, width_margin)
    if len(rows) == 0:
        return np.zeros((0, len(mus)), dtype=bool), {"taken": 0, "collision": 0, "empty": 0, "no_fc": 0}
    P = rows_to_poses(rows)
    free = geo.collision_free(P, rows[:, 1], rows[:, 3])
    full = np.zeros(len(rows), dtype=bool)
    full[free] = geo.non_empty(P[free], rows[free, 1], rows[free, 3])
    mu = np.full(len(rows), np.inf)
    for o in np.unique(owner[full]):
        sel = np.flatnonzero(full & (owner == o))
        inv = np.linalg.inv(geo.poses[o])
        Ro = np.einsum("ij,njk->nik", inv[:3, :3], P[sel, :3, :3])
        to = P[sel, :3, 3] @ inv[:3, :3].T + inv[:3, 3]
        mu[sel] = force_closure_mu(geo.meshes[o], Ro, to, rows[sel, 1], rows[sel, 3],
                                   AP_GEOMETRY.pad_length, AP_GEOMETRY.finger_thickness)
    success = mu[:, None] <= np.asarray(mus)[None] + 1e-9
    stats = {"taken": len(rows), "collision": int((~free).sum()),
             "empty": int((free & ~full).sum()), "no_fc": int((full & ~np.isfinite(mu)).sum())}
    return success, stats


def precision_curve(success: NDArray[np.bool_], top_k: int = 50) -> FloatArray:
    """(top_k, μ) precision@k with denominator k (zero-padded past the taken grasps)."""
    s = np.zeros((top_k, success.shape[1]))
    s[: len(success)] = success[:top_k]
    return np.cumsum(s, axis=0) / np.arange(1, top_k + 1)[:, None]


def random_grasps(depth: NDArray[np.float32], K: FloatArray, rng: np.random.Generator,
                  n: int = 200) -> GraspSet:
    """``n`` uniform random grasps centred on random valid depth points (camera frame)."""
    from scipy.spatial.transform import Rotation

    v, u = np.nonzero(depth > 0)
    if len(v) == 0:
        return GraspSet.empty()
    k = rng.integers(len(v), size=n)
    z = depth[v[k], u[k]].astype(np.float64)
    t = pixels_to_points(u[k], v[k], z, K)
    R = Rotation.random(n, random_state=rng).as_matrix()
    return GraspSet.from_components(rng.random(n), rng.uniform(0.01, 0.085, n), R, t,
                                    depths=rng.choice([0.01, 0.02, 0.03, 0.04], n), heights=0.02)


@dataclass
class TrackAP:
    track: str
    detector: str
    views: int = 0
    curves: list[FloatArray] = field(default_factory=list)
    stats: dict[str, int] = field(default_factory=dict)
    detect_s: float = 0.0
    errors: int = 0

    def ap(self, mu: float | None = None) -> float:
        if not self.curves:
            return 0.0
        c = np.stack(self.curves)                     # (views, k, μ)
        if mu is None:
            return float(100 * c.mean())
        j = int(np.flatnonzero(np.isclose(AP_MUS, mu))[0])
        return float(100 * c[:, :, j].mean())

    def view_aps(self) -> list[float]:
        """AP of each view in evaluation order; their mean is :meth:`ap` (every view weighs the
        same), so two detectors on the same views can be compared view by view (paired)."""
        return [float(100 * c.mean()) for c in self.curves]


def _scene_geometry(suite: Any, track: str, scene: int, root: Path) -> tuple[SceneGeometry, Any, Any]:
    from simbench.world.scene import scene_assets

    sdir = scene_dir(root, track, scene)
    meta = json.loads((sdir / "scene.json").read_text())
    assets = scene_assets(suite, track, scene)
    poses = np.array([o["pose"] for o in meta["objects"]])
    meshes = [(np.asarray(a.visual.vertices, dtype=np.float64), np.asarray(a.visual.faces)) for a in assets]
    geo = SceneGeometry.build(meshes, poses, np.arange(len(assets)), meta["table_height"])
    return geo, meta, assets


def _observation(view: dict[str, Any], meta: dict[str, Any], assets: Any, privileged: bool) -> Any:
    from simbench.api.detector import Observation, Privileged

    priv = None
    if privileged:
        n = len(assets)
        priv = Privileged(
            clean_depth=view["depth_clean"], segmentation=view["segmentation"],
            object_ids=np.arange(n, dtype=np.int64), object_names=tuple(o["name"] for o in meta["objects"]),
            object_poses=np.asarray(view["object_poses"]),
            object_meshes=tuple((a.visual.vertices.copy(), a.visual.faces.copy()) for a in assets),
            object_kinds=tuple(o["material"] for o in meta["objects"]), table_height=meta["table_height"])
    return Observation(rgb=view["rgb"], depth=view["depth"].astype(np.float32), K=view["K"],
                       world_T_cam=view["world_T_cam"], privileged=priv)


def evaluate_dataset(detector: str, root: Path, split: str = "test", tracks: tuple[str, ...] | None = None,
                     max_scenes: int | None = None, max_views: int | None = None,
                     top_k: int = 50, per_object: int = 10, detect_timeout: float | None = None,
                     width_margin: float = 0.0, log: Any = None) -> list[TrackAP]:
    """AP of ``detector`` on the ``split`` scenes of the dataset in ``root``, per track."""
    from simbench.world.suite import load_suite, stable_seed

    root = Path(root)
    meta = json.loads((root / "meta.json").read_text())
    splits = json.loads((root / "split.json").read_text())
    suite = load_suite(root / "suite.toml")
    det = None
    if detector not in REFERENCE_DETECTORS:
        from simbench.api.registry import get_detector

        det = get_detector(detector)
    out = []
    for track in tracks or tuple(meta["scenes"]):
        res = TrackAP(track=track, detector=detector)
        scenes = splits[track][split] if split != "all" else meta["scenes"][track]
        for scene in scenes[:max_scenes]:
            if not (scene_dir(root, track, scene) / "scene.json").is_file():
                continue
            geo, smeta, assets = _scene_geometry(suite, track, scene, root)
            labels = np.load(scene_dir(root, track, scene) / "labels.npy") if detector == "labels" else None
            for v in range(meta["views"])[:max_views]:
                p = view_path(root, track, scene, v)
                if not p.is_file():
                    continue
                view = read_view(p)
                t0 = time.perf_counter()
                seed = int(stable_seed(suite.name, track, scene, v, "detector").generate_state(1)[0])
                if detector == "labels":
                    assert labels is not None
                    grasps = view_labels(labels, view)
                elif detector == "random":
                    grasps = random_grasps(view["depth"], view["K"], np.random.default_rng(seed))
                else:
                    from simbench.harness.detector_call import call_detector

                    assert det is not None
                    det.reset(seed)
                    obs = _observation(view, smeta, assets, bool(getattr(det, "needs_privileged", False)))
                    call = call_detector(det, obs, detect_timeout)
                    grasps = call.grasps if call.grasps is not None and not call.error else GraspSet.empty()
                    res.errors += int(bool(call.error))
                res.detect_s += time.perf_counter() - t0
                success, stats = evaluate_grasps(geo, grasps, view["world_T_cam"], top_k, per_object,
                                                 width_margin=width_margin)
                res.curves.append(precision_curve(success, top_k))
                for k, n in stats.items():
                    res.stats[k] = res.stats.get(k, 0) + n
                res.views += 1
            if log:
                log(f"{detector} {track} scene {scene}: AP so far {res.ap():.2f} over {res.views} views")
        out.append(res)
    return out


def format_table(results: list[TrackAP]) -> str:
    """GA-Grasp Table 1 layout (Methods | AP % | AP_0.8 % | AP_0.4 %), one block per track."""
    lines = []
    for track in dict.fromkeys(r.track for r in results):
        rows = [r for r in results if r.track == track]
        views = max(r.views for r in rows)
        lines.append(f"Track {track} ({views} views)")
        lines.append(f"{'Methods':<24}{'AP %':>8}{'AP_0.8 %':>11}{'AP_0.4 %':>11}")
        for r in rows:
            lines.append(f"{r.detector:<24}{r.ap():>8.2f}{r.ap(0.8):>11.2f}{r.ap(0.4):>11.2f}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"
