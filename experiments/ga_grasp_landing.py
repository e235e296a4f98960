"""Do a detector's first-choice grasps land a finger on glass it cannot see? An offline proxy
for the closed loop's `collision` attempts (a fingertip blocked on the target).

For each dataset view, the detector's ``TOP`` best-scored grasps (the closed loop tries them in
score order) are checked against the *true* scene: the simbench 2F-85 gripper
(``simbench.geometry.gripper.DEFAULT_GEOMETRY``) pre-shaped and swept over the last 10 cm of
the approach, exactly as the detector's own collision check does on the observed cloud, but on
the objects' true surface samples. Each grasp also gets its *blind share*
(:func:`simbench.geometry.depth_holes.finger_blind_share`: the share of the swept fingers'
volume whose pixels have no depth). The first table splits true collisions by blind share;
the second reorders the returned grasps by score factors of the blind share and counts the
true collisions of the first and the first three.

    python experiments/ga_grasp_landing.py SPEC DATA SPLIT TRACK N_SCENES N_VIEWS [TOP]
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from simbench.api.registry import get_detector
from simbench.dataset.storage import read_view, view_path
from simbench.evaluation.ap import _observation, _scene_geometry
from simbench.geometry.depth_holes import finger_blind_share
from simbench.geometry.gripper import DEFAULT_GEOMETRY, collision_free
from simbench.world.suite import load_suite, stable_seed

BINS = (-0.01, 0.0, 0.05, 0.15, 0.3, 1.01)
RULES = {
    "scores as given": lambda s: np.ones_like(s),
    "x0.5 where share > 0": lambda s: np.where(s > 0, 0.5, 1.0),
    "x0.5 where share > 0.02": lambda s: np.where(s > 0.02, 0.5, 1.0),
    "x0.5 where share > 0.05": lambda s: np.where(s > 0.05, 0.5, 1.0),
    "x0.25 where share > 0": lambda s: np.where(s > 0, 0.25, 1.0),
    "x0.5 where share > 0.15": lambda s: np.where(s > 0.15, 0.5, 1.0),
    "x(1 - share)": lambda s: 1.0 - s,
    "x(1 - share)^4": lambda s: (1.0 - s) ** 4,
}


def _pct(hits: np.ndarray) -> str:
    return f"{100 * hits.mean():.1f} %" if hits.size else "—"


def main(spec: str, data: str, split: str, track: str, n_scenes: int, n_views: int, top: int = 5) -> None:
    root = Path(data)
    suite = load_suite(root / "suite.toml")
    scenes = json.loads((root / "split.json").read_text())[track][split][:n_scenes]
    det = get_detector(spec)
    rows: list[tuple[int, float, bool]] = []
    reorder: dict[str, list[np.ndarray]] = {}
    for scene in scenes:
        geo, meta, assets = _scene_geometry(suite, track, scene, root)
        for v in range(n_views):
            view = read_view(view_path(root, track, scene, v))
            det.reset(int(stable_seed(suite.name, track, scene, v, "detector").generate_state(1)[0]))
            obs = _observation(view, meta, assets, False)
            gs = det.detect(obs)
            if len(gs) == 0:
                continue
            T = np.asarray(obs.world_T_cam, dtype=np.float64)
            P = gs.to_world(T)
            w, d = gs.widths, gs.depths
            free = collision_free(geo.samples, P, w, d, geo.table_height, sweep=0.10,
                                  geometry=DEFAULT_GEOMETRY, tree=geo.tree)
            depth = np.asarray(obs.depth)
            share = finger_blind_share(np.isfinite(depth) & (depth > 0), np.asarray(obs.K), T, P, w, d)
            for name, factor in RULES.items():
                o = np.argsort(-gs.scores * factor(share), kind="stable")[:top]
                reorder.setdefault(name, []).append((~free[o]).astype(float))
            order = np.argsort(-gs.scores, kind="stable")[:top]
            rows += [(rank, float(s), bool(f)) for rank, (s, f) in enumerate(zip(share[order], free[order]))]
    r = np.array([x[0] for x in rows])
    s = np.array([x[1] for x in rows])
    f = np.array([x[2] for x in rows])
    print(f"{spec}: {track} {split} scenes {scenes[0]}..{scenes[-1]}, {n_views} views, top {top}: "
          f"{len(rows)} grasps, true collision {100 * (~f).mean():.1f} % (rank 0: {100 * (~f[r == 0]).mean():.1f} %)")
    print("| blind share | grasps | true collision | rank-0 grasps | rank-0 collision |")
    print("|---|--:|--:|--:|--:|")
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        m = (s > lo) & (s <= hi)
        m0 = m & (r == 0)
        print(f"| ({lo:.2f}, {hi:.2f}] | {m.sum()} | {_pct(~f[m])} | {m0.sum()} | {_pct(~f[m0])} |")
    print("\n| order | rank-0 collision | top-3 collision |\n|---|--:|--:|")
    for name, hits in reorder.items():
        r0 = np.mean([h[0] for h in hits])
        r3 = np.mean(np.concatenate([h[:3] for h in hits]))
        print(f"| {name} | {100 * r0:.1f} % | {100 * r3:.1f} % |")


if __name__ == "__main__":
    a = sys.argv[1:]
    main(a[0], a[1], a[2], a[3], int(a[4]), int(a[5]), *(int(x) for x in a[6:7]))
