"""Measure HUDR on rendered table4 frames: segmentation IoU vs ground truth, grasps, time.

``python -m experiments.hudr_measure --track general --scenes 1-7`` renders the first wrist
frame of each scene (trial 0, seed 0, as ``tests/frames.py``), runs the segmenter and the
detector on the frame *without* its ground truth, and only then scores them with it:

- per object, the best IoU of a predicted instance; *matched* when ≥ 0.5;
- grasps per frame, and the share whose centre lies within 2 cm of a visible object
  surface point (clean depth, ``tests/frames.fraction_on_objects``'s rule; a grasp across
  a cup's rim has its centre in the air inside the cup and fails this rule);
- objects *covered*: the share of objects onto whose mask some grasp centre projects;
- wall and CPU (process) time of ``detect`` per frame; the first frame includes one-off
  library start-up.

This module imports the simulator (it renders); the detector modules never do.
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.detector import Observation
from simbench.detectors.hudr.detector import HUDRDetector
from simbench.harness.episode import scene_frame
from simbench.world.suite import load_suite


def render(track: str, scene: int) -> Observation:
    """First wrist frame of table4 ``track`` ``scene`` (trial 0, seed 0), ground truth attached."""
    return scene_frame(load_suite("table4"), track, scene)


def best_ious(labels: np.ndarray, obs: Observation) -> np.ndarray:
    """Per visible ground-truth object, the best IoU of a predicted instance."""
    priv = obs.privileged
    assert priv is not None
    out = []
    for i in priv.object_ids:
        m = priv.segmentation == i
        if m.any():
            out.append(max((np.sum(m & (labels == k)) / np.sum(m | (labels == k))
                            for k in np.unique(labels[m]) if k >= 0), default=0.0))
    return np.asarray(out)


def on_objects(t: np.ndarray, obs: Observation, radius: float = 0.02) -> np.ndarray:
    """Per grasp centre ``t`` (N, 3), whether a visible object point is within ``radius``."""
    priv = obs.privileged
    assert priv is not None
    v, u = np.nonzero((priv.segmentation >= 0) & (priv.clean_depth > 0))
    z = priv.clean_depth[v, u].astype(np.float64)
    K = obs.K
    pts = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], 1)[::7]
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    d2 = ((t[:, None, :] - pts[None]) ** 2).sum(-1).min(1)
    return d2 <= radius * radius


def covered(t: np.ndarray, obs: Observation) -> np.ndarray:
    """Per visible object, whether some grasp centre ``t`` (N, 3) projects onto its mask."""
    priv = obs.privileged
    assert priv is not None
    seg = priv.segmentation
    ids = [i for i in priv.object_ids if np.any(seg == i)]
    if len(t) == 0:
        return np.zeros(len(ids), dtype=bool)
    K = obs.K
    u = np.clip(np.round(K[0, 0] * t[:, 0] / t[:, 2] + K[0, 2]).astype(int), 0, seg.shape[1] - 1)
    v = np.clip(np.round(K[1, 1] * t[:, 1] / t[:, 2] + K[1, 2]).astype(int), 0, seg.shape[0] - 1)
    hit = set(seg[v, u].tolist())
    return np.array([i in hit for i in ids], dtype=bool)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", default="general", help="table4 track")
    ap.add_argument("--scenes", default="1-7", help="scene range a-b (inclusive)")
    args = ap.parse_args(argv)
    a, _, b = args.scenes.partition("-")
    scenes = range(int(a), int(b or a) + 1)
    det = HUDRDetector()
    all_iou, all_on, all_cov, times, cpus, counts = [], [], [], [], [], []
    for s in scenes:
        obs = render(args.track, s)
        det.reset(0)
        t0, c0 = time.perf_counter(), time.process_time()
        gs = det.detect(dataclasses.replace(obs, privileged=None))
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        gs.validate()
        seg = det.last_segmentation
        iou = best_ious(seg.labels, obs) if seg is not None else np.zeros(0)
        on = on_objects(gs.array[:, 13:16], obs)
        cov = covered(gs.array[:, 13:16], obs)
        all_cov.append(cov)
        all_iou.append(iou)
        all_on.append(on)
        times.append(dt)
        cpus.append(cpu)
        counts.append(len(gs))
        print(f"{args.track} scene {s}: objects {len(iou)}, matched@0.5 {np.sum(iou >= 0.5)}, "
              f"mean IoU {iou.mean():.2f}, instances {seg.n_instances if seg else 0}, "
              f"grasps {len(gs)}, covered {cov.sum()}/{cov.size}, on objects {on.mean() if on.size else float('nan'):.2f}, "
              f"detect {dt:.2f} s ({cpu:.2f} s CPU)", flush=True)
    iou, on, cov = np.concatenate(all_iou), np.concatenate(all_on), np.concatenate(all_cov)
    print(f"{args.track} total: objects {iou.size}, matched@0.5 {np.mean(iou >= 0.5):.3f}, "
          f"mean best IoU {iou.mean():.3f}, covered {cov.mean():.3f}, grasps/frame {np.mean(counts):.1f}, "
          f"on objects {on.mean() if on.size else float('nan'):.3f}, "
          f"detect median {np.median(times):.2f} s wall (max {np.max(times):.2f}), "
          f"{np.median(cpus):.2f} s CPU")


if __name__ == "__main__":
    main()
