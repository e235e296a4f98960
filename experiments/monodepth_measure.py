"""Detector-level numbers of ``monodepth`` on rendered table4 frames (for its card).

``python -m experiments.monodepth_measure [--weights PATH] [--scenes 1,2]``: for each track and
scene, the first wrist frame of trial 0 (``tests/frames.py``'s frame, rebuilt here from
the same calls), the detector run on RGB only (the frame's depth zeroed, no ground truth),
and printed: grasps, the share whose centre lies within 2 cm of a visible object surface
point (clean depth + segmentation, used only for scoring), depth time and detect time; the
``antipodal`` detector on the sensor depth beside it.

This module renders with MuJoCo (through simbench.harness.episode); the detector does not.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np

__all__ = ["fraction_on_objects", "main"]


def fraction_on_objects(grasp_t: np.ndarray, obs, radius: float = 0.02) -> float:
    """Share of grasp centres (N, 3, camera frame) within ``radius`` of a visible object point."""
    p = obs.privileged
    if len(grasp_t) == 0:
        return 0.0
    v, u = np.nonzero((p.segmentation >= 0) & (p.clean_depth > 0))
    z = p.clean_depth[v, u].astype(np.float64)
    K = obs.K
    pts = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], 1)[::7]
    d2 = ((grasp_t[:, None, :] - pts[None]) ** 2).sum(-1).min(1)
    return float(np.mean(d2 <= radius * radius))


def _frame(track: str, scene: int):
    import simbench  # noqa: F401  (MUJOCO_GL before mujoco)
    from simbench.harness.episode import scene_frame
    from simbench.world.suite import load_suite

    return scene_frame(load_suite("table4"), track, scene)


def main(argv: list[str] | None = None) -> int:
    """Command line (module doc)."""
    import torch

    from simbench.api.detector import Observation
    from simbench.detectors.antipodal import AntipodalDetector
    from simbench.detectors.monodepth.detector import MonoDepthDetector

    ap = argparse.ArgumentParser(prog="python -m experiments.monodepth_measure", description=__doc__.split("\n")[0])
    ap.add_argument("--weights", default=None, help="model.pt (default: the shipped weights)")
    ap.add_argument("--scenes", default="1", help="comma list of table4 scene indices (default 1)")
    ap.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    args = ap.parse_args(argv)
    torch.set_num_threads(max(1, args.threads))
    det = MonoDepthDetector(weights=args.weights)
    print("| track | scene | detector | grasps | on objects | depth s | detect s |")
    print("|---|---|---|---|---|---|---|")
    for track in ("general", "transparent"):
        for scene in (int(s) for s in args.scenes.split(",")):
            obs = _frame(track, scene)
            blind = Observation(rgb=obs.rgb, depth=np.zeros_like(obs.depth), K=obs.K, world_T_cam=obs.world_T_cam)
            det.reset(0)
            t0 = time.perf_counter()
            det.predict(blind)
            t1 = time.perf_counter()
            g = det.detect(blind)
            t2 = time.perf_counter()
            print(f"| {track} | {scene} | monodepth (RGB only) | {len(g)} | "
                  f"{fraction_on_objects(g.array[:, 13:16], obs):.3f} | {t1 - t0:.2f} | {t2 - t1:.2f} |")
            ref = AntipodalDetector()
            ref.reset(0)
            t0 = time.perf_counter()
            g = ref.detect(Observation(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam))
            print(f"| {track} | {scene} | antipodal (sensor depth) | {len(g)} | "
                  f"{fraction_on_objects(g.array[:, 13:16], obs):.3f} | – | {time.perf_counter() - t0:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
