"""``simbench dataset generate``: settled scenes → labels → rendered views, resumable, parallel.

One task per (track, scene), run in a spawn process pool (``--workers``):

1. settle the scene's layout exactly like benchmark trial 0 of ``--seed``
   (:func:`simbench.world.trial.start_trial`), or restore it from ``scene.json``;
2. scene labels (:mod:`scene_labels`; object labels cached in ``DIR/object_labels``), written
   to ``labels.npy`` and then ``scene.json`` (the scene's completion marker);
3. each view not yet on disk: camera pose (:func:`views.sample_view_poses`, seeded per scene),
   clean render, depth noise of the suite (seeded per view), normals, in-view label indices,
   written atomically.

Everything is a pure function of (suite, track, scene, view, seed, parameters), so an
interrupted run resumed with the same command produces the same files as an uninterrupted one.
"""
from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from simbench.api.grasps import pose_matrix
from simbench.dataset.labels import LabelParams
from simbench.dataset.storage import (
    FORMAT_VERSION,
    atomic_json,
    atomic_npy,
    scene_dir,
    view_path,
    write_view,
)

__all__ = ["GenerateConfig", "default_split", "generate"]


@dataclass(frozen=True)
class GenerateConfig:
    suite: str = "table4"
    tracks: tuple[str, ...] = ("transparent", "general")
    scenes: tuple[int, ...] = tuple(range(101, 151))
    views: int = 16
    width: int = 640
    height: int = 480
    seed: int = 0
    test_fraction: float = 0.2
    params: LabelParams = field(default_factory=LabelParams)

    def meta(self) -> dict[str, Any]:
        return {"format_version": FORMAT_VERSION, "suite": self.suite, "views": self.views,
                "width": self.width, "height": self.height, "seed": self.seed,
                "label_params": dataclasses.asdict(self.params)}


def default_split(scenes: Sequence[int], test_fraction: float = 0.2) -> dict[str, list[int]]:
    """Disjoint split by scene index: the last ``test_fraction`` (≥ 1 scene) are test."""
    s = sorted(int(x) for x in scenes)
    n_test = max(1, round(test_fraction * len(s))) if len(s) > 1 else 0
    return {"train": s[: len(s) - n_test], "test": s[len(s) - n_test:]}


def _prepare(cfg: GenerateConfig, out: Path) -> Path:
    """Write/merge meta.json, suite.toml and split.json; return the suite path to use."""
    from simbench.world.suite import load_suite

    out.mkdir(parents=True, exist_ok=True)
    suite_path = out / "suite.toml"
    meta_path = out / "meta.json"
    old = json.loads(meta_path.read_text()) if meta_path.is_file() else None
    new = cfg.meta()
    if old is not None:
        diff = [k for k in new if old.get(k) != new[k]]
        if diff:
            raise ValueError(f"{out} holds a dataset made with other settings ({', '.join(diff)}); "
                             "use another --out or the same settings")
        if not suite_path.is_file():
            raise ValueError(f"{out}/meta.json exists but suite.toml is missing")
    else:
        suite = load_suite(cfg.suite)
        src = Path(suite.source) if suite.source else None
        if src is None or not src.is_file():
            raise ValueError(f"suite {cfg.suite!r} has no source file to copy")
        suite_path.write_text(src.read_text())
    tracks = dict(old.get("scenes", {})) if old else {}
    for t in cfg.tracks:
        tracks[t] = sorted(set(tracks.get(t, [])) | set(cfg.scenes))
    new["scenes"] = tracks
    atomic_json(meta_path, new)
    split = {"rule": f"by scene index per track: the last {cfg.test_fraction:.0%} of the "
                     "generated scene indices are test, the rest train",
             **{t: default_split(s, cfg.test_fraction) for t, s in tracks.items()}}
    atomic_json(out / "split.json", split)
    return suite_path


def _scene_task(suite_path: str, track: str, scene: int, cfg: GenerateConfig, out: str) -> dict[str, Any]:
    import mujoco

    import simbench  # noqa: F401 - sets MUJOCO_GL before mujoco loads
    from simbench.dataset.protocol import mesh_key
    from simbench.dataset.scene_labels import in_view, scene_labels
    from simbench.dataset.views import ViewRenderer, sample_view_poses
    from simbench.geometry.pointcloud import normals_from_depth
    from simbench.sensing.depth_noise import DepthNoise
    from simbench.world.scene import build_scene
    from simbench.world.suite import load_suite, stable_seed
    from simbench.world.trial import start_trial

    root = Path(out)
    suite = load_suite(suite_path)
    sdir = scene_dir(root, track, scene)
    sdir.mkdir(parents=True, exist_ok=True)
    todo = [v for v in range(cfg.views) if not view_path(root, track, scene, v).is_file()]
    meta_file = sdir / "scene.json"
    if meta_file.is_file() and not todo:
        return {"track": track, "scene": scene, "views": 0, "skipped": True}
    t0 = time.perf_counter()
    sm = build_scene(suite, track, scene)
    data = mujoco.MjData(sm.model)
    info = sm.info
    if meta_file.is_file():
        meta = json.loads(meta_file.read_text())
        for i, adr in enumerate(info.qpos_adr):
            data.qpos[adr:adr + 7] = meta["objects"][i]["qpos"]
        mujoco.mj_kinematics(sm.model, data)
        labels = np.load(sdir / "labels.npy")
        settle_s = label_s = 0.0
    else:
        start_trial(sm, data, suite, 0, cfg.seed)
        mujoco.mj_kinematics(sm.model, data)
        settle_s = time.perf_counter() - t0
        poses = np.stack([_pose(data, b) for b in info.body_ids])
        t1 = time.perf_counter()
        meshes = [(a.visual.vertices, a.visual.faces) for a in sm.assets]
        labels, _, counts = scene_labels(meshes, poses, info.table_height,
                                         root / "object_labels", cfg.params)
        label_s = time.perf_counter() - t1
        atomic_npy(sdir / "labels.npy", labels)
        atomic_json(meta_file, {
            "suite": suite.name, "track": track, "scene": scene, "seed": cfg.seed, "trial": 0,
            "table_height": info.table_height, "n_labels": len(labels), **counts,
            "objects": [{"index": o.index, "name": o.name, "family": o.family,
                         "material": o.material, "mesh_hash": mesh_key(*meshes[o.index]),
                         "pose": poses[o.index].tolist(),
                         "qpos": data.qpos[info.qpos_adr[o.index]:info.qpos_adr[o.index] + 7].tolist()}
                        for o in info.objects],
            "settle_s": round(settle_s, 3), "label_s": round(label_s, 3)})
    poses = np.stack([_pose(data, b) for b in info.body_ids])
    t2 = time.perf_counter()
    rend = ViewRenderer.build(sm, cfg.width, cfg.height)
    try:
        rend.set_objects(sm, data)
        cams = sample_view_poses(cfg.views, np.random.default_rng(
            stable_seed(suite.name, track, scene, cfg.seed, "views")),
            centre=np.array([*suite.workspace.center, info.table_height]))
        noise = DepthNoise(suite.noise)
        for v in todo:
            frame = rend.render(cams[v])
            rng = np.random.default_rng(stable_seed(suite.name, track, scene, cfg.seed, "noise", v))
            depth = noise.apply(frame, info.object_kinds, rng)
            idx = np.flatnonzero(in_view(labels, frame.world_T_cam, frame.K, cfg.width, cfg.height))
            write_view(view_path(root, track, scene, v), rgb=frame.rgb, depth=depth,
                       depth_clean=frame.depth, normals=normals_from_depth(frame.depth, frame.K),
                       segmentation=frame.segmentation, K=frame.K, world_T_cam=frame.world_T_cam,
                       object_poses=poses, object_ids=np.arange(len(poses)), label_index=idx)
    finally:
        rend.close()
    render_s = time.perf_counter() - t2
    return {"track": track, "scene": scene, "views": len(todo), "skipped": False,
            "settle_s": settle_s, "label_s": label_s, "render_s": render_s,
            "n_labels": len(labels)}


def _pose(data: Any, body: int) -> np.ndarray:
    return pose_matrix(data.xmat[body].reshape(3, 3), data.xpos[body])


def generate(cfg: GenerateConfig, out: Path, workers: int = 1,
             log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Generate (or complete) the dataset in ``out``; returns counts and throughput."""
    log = log or (lambda s: print(s, file=sys.stderr, flush=True))
    suite_path = str(_prepare(cfg, Path(out)))
    # Order (the output does not depend on it): the test split first, then the train scenes,
    # tracks interleaved, so a partly generated set already has both tracks and a test split.
    split = default_split(cfg.scenes, cfg.test_fraction)
    tasks = [(t, s) for part in ("test", "train") for s in split[part] for t in cfg.tracks]
    t0 = time.perf_counter()
    results: list[dict[str, Any]] = []

    def done(r: dict[str, Any]) -> None:
        results.append(r)
        what = "complete, skipped" if r.get("skipped") else (
            f"{r['views']} views, {r['n_labels']} labels, settle {r['settle_s']:.1f} s, "
            f"labels {r['label_s']:.1f} s, render {r['render_s']:.1f} s")
        log(f"[{len(results)}/{len(tasks)}] {r['track']} scene {r['scene']}: {what}")

    if workers <= 1:
        for t, s in tasks:
            done(_scene_task(suite_path, t, s, cfg, str(out)))
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
            futs = [pool.submit(_scene_task, suite_path, t, s, cfg, str(out)) for t, s in tasks]
            for f in as_completed(futs):
                done(f.result())
    wall = time.perf_counter() - t0
    views = sum(r["views"] for r in results)
    render = sum(r.get("render_s", 0.0) for r in results)
    return {"scenes": len(tasks), "views": views, "wall_s": wall,
            "views_per_s": views / wall if wall > 0 else 0.0,
            "render_views_per_s": views / render if render > 0 else 0.0,
            "label_s": sum(r.get("label_s", 0.0) for r in results), "workers": workers}
