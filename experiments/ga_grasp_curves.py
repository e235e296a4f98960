"""Merge the lanes of ``experiments/ga_grasp_curves.sh`` into ga_grasp's two learning curves.

    python -m experiments.ga_grasp_curves RUNS_DIR [--out results/ga_grasp]

Writes ``learning_curve.{csv,png}`` (test AP against steps, all training scenes) and
``data_curve.{csv,png}`` (test AP against training scenes per track at 2000 steps; its
full-data point is the 2000-step run of the steps curve).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from experiments import data_curve, learning_curve

DATA = Path("data/table4-train")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path)
    ap.add_argument("--out", type=Path, default=Path("results/ga_grasp"))
    args = ap.parse_args()
    steps = pd.concat([pd.read_csv(p) for p in sorted(args.runs.glob("steps_*.csv"))]).sort_values("steps")
    scenes = pd.concat([pd.read_csv(p) for p in sorted(args.runs.glob("scenes_*.csv"))])
    split = json.loads((DATA / "split.json").read_text())
    n_full = min(len(p["train"]) for p in split.values() if isinstance(p, dict))
    views = sum(len(list((DATA / t / f"scene_{s:04d}").glob("view_*")))
                for t, p in split.items() if isinstance(p, dict) for s in p["train"])
    full = steps[steps.steps == 2000].assign(scenes=n_full, train_views=views)
    scenes = pd.concat([scenes, full[scenes.columns]]).sort_values("scenes")
    args.out.mkdir(parents=True, exist_ok=True)
    steps.to_csv(args.out / "learning_curve.csv", index=False, float_format="%.4f")
    scenes.to_csv(args.out / "data_curve.csv", index=False, float_format="%.4f")
    learning_curve.plot(steps, args.out / "learning_curve.png", "ga_grasp")
    data_curve.plot(scenes, args.out / "data_curve.png", "ga_grasp", 2000)
    print(steps.to_string(index=False))
    print(scenes.to_string(index=False))


if __name__ == "__main__":
    main()
