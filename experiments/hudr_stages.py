"""Where HUDR loses objects: per-stage counts over closed-loop table4 episodes.

``python -m experiments.hudr_stages --scenes 7 --trials 1 --out results/hudr/stages.md``
plays table4 episodes with ``hudr`` (the harness's own episode loop) and, at every
``detect`` call, scores the detector's :class:`~simbench.detectors.hudr.detector.StageCounts`
against the ground truth of that moment (a clean render of the same state; the detector never
sees it). Each object on the table with ≥ 100 visible pixels is assigned the furthest stage
it reached:

- ``unsegmented``: no predicted instance lies mostly (≥ 50 %) on it and covers ≥ 5 % of its
  mask; an object split into several such instances (a box's top and side) reaches the
  furthest stage of any of them, and the table counts it once more under ``split``;
- ``few points``: its instance has < ``min_cluster`` points above the table;
- ``no cluster``: DBSCAN + the consistency check keep no cluster;
- ``no plane``: RANSAC finds no top plane within 45° of the table normal;
- ``no candidate``: the plane gives no 2F-85 candidate (wider than 80 mm, too flat);
- ``all collide``: every candidate fails the collision check;
- ``cut by NMS``: free candidates, none among the ``top_k`` kept;
- ``grasp``: at least one output grasp.

The table counts objects over all calls, and separately over the calls that returned no
grasp at all (those end an episode with objects left: ``no_grasp``).
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.detector import Observation
from simbench.api.grasps import GraspSet
from simbench.detectors.hudr.detector import HUDRDetector, StageCounts
from simbench.harness.episode import SceneRuntime, run_episode
from simbench.world.suite import load_suite

STAGES = ("unsegmented", "few points", "no cluster", "no plane", "no candidate", "all collide",
          "cut by NMS", "grasp")


class Traced(HUDRDetector):
    """``hudr`` that scores each call's stage counts against the runtime's ground truth."""

    def __init__(self, rt: SceneRuntime) -> None:
        super().__init__()
        self.rt = rt
        self.calls: list[tuple[bool, list[str]]] = []  # (returned grasps, stage per object)
        self.split = 0

    def detect(self, obs: Observation) -> GraspSet:
        out = super().detect(obs)
        truth = self.rt.camera.render(self.rt.data).segmentation
        stages = []
        seg, st = self.last_segmentation, self.last_stages
        size = None if seg is None else np.bincount(seg.labels[seg.labels >= 0], minlength=seg.n_instances)
        for obj in np.unique(truth[truth >= 0]):
            mask = truth == obj
            if mask.sum() < 100:
                continue
            if seg is None or st is None:
                stages.append("unsegmented")
                continue
            labels = seg.labels[mask]
            on = np.bincount(labels[labels >= 0], minlength=seg.n_instances)
            parts = np.flatnonzero((on >= 0.5 * size) & (on >= 0.05 * mask.sum()) & (on > 0))
            if parts.size == 0:
                stages.append("unsegmented")
                continue
            self.split += parts.size > 1
            stages.append(STAGES[max(self._reached(st, int(i)) for i in parts)])
        self.calls.append((len(out) > 0, stages))
        return out

    def _reached(self, st: StageCounts, i: int) -> int:
        """Index in STAGES of the furthest stage instance ``i`` reached."""
        passed = [st.points[i] >= self.min_cluster, st.clusters[i] > 0, st.planes[i] > 0,
                  st.candidates[i] > 0, st.free[i] > 0, st.kept[i] > 0]
        return 1 + (passed.index(False) if False in passed else 6)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", default="general,transparent")
    ap.add_argument("--scenes", type=int, default=7)
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    suite = load_suite("table4")
    lines = ["# HUDR: the stage each object on the table reached, per detect call", "",
             f"`python -m experiments.hudr_stages --tracks {args.tracks} --scenes {args.scenes} "
             f"--trials {args.trials} --seed {args.seed}` (table4; objects with ≥ 100 visible pixels).", ""]
    header = "| track | calls | objects | " + " | ".join(STAGES) + " | split |"
    rows = {"all calls": [], "calls with no grasp": []}
    for track in args.tracks.split(","):
        every: Counter[str] = Counter()
        empty: Counter[str] = Counter()
        n_all = n_empty = split = 0
        for scene in range(args.scenes):
            rt = SceneRuntime.build(suite, track, scene)
            try:
                for trial in range(args.trials):
                    det = Traced(rt)
                    run_episode(rt, det, trial, args.seed)
                    split += det.split
                    for gave, stages in det.calls:
                        every.update(stages)
                        n_all += 1
                        if not gave:
                            empty.update(stages)
                            n_empty += 1
            finally:
                rt.close()
            print(f"{track} scene {scene}: {dict(every)}", flush=True)
        for name, counts, n in (("all calls", every, n_all), ("calls with no grasp", empty, n_empty)):
            total = sum(counts.values())
            cells = " | ".join(f"{counts[s]} ({100 * counts[s] / total:.0f} %)" if total else "—"
                               for s in STAGES)
            tail = f" {split} |" if counts is every else " — |"
            rows[name].append(f"| {track} | {n} | {total} | {cells} |{tail}")
    for name, body in rows.items():
        lines += [f"## {name}", "", header, "|" + "---|" * (4 + len(STAGES)), *body, ""]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)


if __name__ == "__main__":
    main()
