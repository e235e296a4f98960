"""The grasps detectors choose, drawn on the frames they saw: one JPEG grid per track.

``python -m experiments.draw_grasps --detectors ggcnn,grconvnet,antipodal --track general
--scenes 0,3,6 --top 5 --out results/grasps/general.jpg`` renders the first wrist frame of
each table4 scene (trial 0, seed 0; the detector gets the noisy frame, never its ground
truth), runs each detector on it (``reset(0)``) and draws its ``top`` best grasps as the
2F-85 would execute them (:func:`simbench.harness.thumbnail.draw_gripper`: the two fingers
at ± width / 2 from the fingertips to the palm, the palm bar, the approach stem; white dots
at the fingertips), best first from green to red, on the RGB frame with the ground-truth
object outlines in white. Rows are scenes, columns detectors; each tile names the detector,
the number of grasps it returned and the best one's width and depth.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.detector import Observation
from simbench.api.grasps import grasp_to_tcp
from simbench.api.registry import get_detector
from simbench.geometry.gripper import DEFAULT_GEOMETRY
from simbench.harness.episode import scene_frame
from simbench.harness.thumbnail import draw_gripper
from simbench.world.suite import load_suite

TILE = (400, 300)  # (w, h) of one tile


def rank_colour(rank: int, n: int) -> tuple[int, int, int]:
    """BGR from green (best) through yellow to red (the n-th)."""
    f = rank / max(1, n - 1)
    return 0, int(round(220 * (1 - f) + 60 * f)), int(round(40 + 215 * f))


def tile(obs: Observation, detector: str, top: int) -> np.ndarray:
    """The frame with ``detector``'s best ``top`` grasps and the ground-truth outlines."""
    det = get_detector(detector)
    if hasattr(det, "reset"):
        det.reset(0)
    noisy = obs if getattr(det, "needs_privileged", False) else Observation(
        rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam)
    gs = det.detect(noisy).sort_by_score()
    img = cv2.cvtColor(np.ascontiguousarray(obs.rgb), cv2.COLOR_RGB2BGR)
    if obs.privileged is not None:
        seg = obs.privileged.segmentation
        for i in np.unique(seg[seg >= 0]):
            contours, _ = cv2.findContours((seg == i).astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(img, contours, -1, (255, 255, 255), 1, cv2.LINE_AA)
    n = min(top, len(gs))
    world = gs.to_world(obs.world_T_cam)
    tcp = grasp_to_tcp(world, gs.depths, DEFAULT_GEOMETRY.pad_length)
    for r in reversed(range(n)):  # the best drawn last, on top
        draw_gripper(img, tcp[r], float(gs.widths[r]), obs.K, obs.world_T_cam, rank_colour(r, n), 1.0, 2)
    img = cv2.resize(img, TILE, interpolation=cv2.INTER_AREA)
    label = f"{detector}: {len(gs)} grasps"
    if n:
        label += f", best w {1e3 * gs.widths[0]:.0f} mm d {1e3 * gs.depths[0]:.0f} mm"
    cv2.rectangle(img, (0, 0), (TILE[0], 22), (0, 0, 0), -1)
    cv2.putText(img, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--detectors", default="ggcnn,grconvnet,antipodal")
    ap.add_argument("--track", default="general")
    ap.add_argument("--scenes", default="0,3,6", help="comma list of scene indices")
    ap.add_argument("--top", type=int, default=5)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    suite = load_suite("table4")
    rows = []
    for scene in (int(s) for s in args.scenes.split(",")):
        obs = scene_frame(suite, args.track, scene)
        rows.append(np.hstack([tile(obs, d, args.top) for d in args.detectors.split(",")]))
        print(f"{args.track} scene {scene} drawn", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 85])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
