"""Merge the lanes of ``experiments/ga_grasp_curves.sh`` into ga_grasp's two learning curves.

    python -m experiments.ga_grasp_curves RUNS_DIR [--out results/ga_grasp]

Writes ``learning_curve.csv`` (test AP against steps, all training scenes),
``data_curve.csv`` (test AP against training scenes per track at 2000 steps; its full-data
point is the 2000-step run of the steps curve) and ``learning_curves.png`` (both). Where a point's closed-loop run
exists (``RUNS_DIR/cl_steps_S`` or ``cl_scenes_N``: table4 7 × 2, seed 0, made by
``simbench run --detector "ga_grasp[weights=MODEL]" --suite table4 --scenes 7 --trials 2
--seed 0 --out RUNS_DIR/cl_...``), its success and completion per track are added as columns.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from simbench.evaluation.metrics import completion_rate, success_rate

DATA = Path("data/table4-train")
# The shipped weights on the same measures: test AP (results/compare/ap/ga_grasp.md) and
# trials 0-1 of the 7 × 10 comparison run (results/compare/table4/ga_grasp), the same
# episodes as each point's 7 × 2.
SHIPPED = {"AP_transparent": 31.68, "AP_general": 56.83, "success_transparent": 62.2, "success_general": 91.3}


def closed_loop(run: Path) -> dict[str, float]:
    """Success and completion per track of the run folder ``run`` (empty if it has no tables)."""
    if not (run / "episodes.parquet").is_file():
        return {}
    att, eps = pd.read_parquet(run / "attempts.parquet"), pd.read_parquet(run / "episodes.parquet")
    out: dict[str, float] = {}
    for track in sorted(eps.track.unique()):
        out[f"success_{track}"] = 100 * success_rate(att[att.track == track])
        out[f"completion_{track}"] = 100 * completion_rate(eps[eps.track == track])
    return out


def plot(steps: pd.DataFrame, scenes: pd.DataFrame, shipped: dict[str, float], path: Path) -> None:
    """Test AP (top) and 7 × 2 closed-loop success (bottom) against steps (left) and scenes (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(9, 6), sharey="row")
    for j, (df, x, label) in enumerate(((steps, "steps", "training steps (all 39 scenes per track)"),
                                        (scenes, "scenes", "training scenes per track (2000 steps)"))):
        for i, what in enumerate(("AP", "success")):
            for track, colour in (("transparent", "tab:blue"), ("general", "tab:orange")):
                col = f"{what}_{track}"
                if col in df:
                    ax[i, j].plot(df[x], df[col], marker="o", color=colour, label=track)
                if col in shipped:
                    ax[i, j].axhline(shipped[col], color=colour, ls="--", lw=0.8)
            ax[i, j].set_xscale("log", base=2)
            ax[i, j].set_xticks(df[x], [str(int(v)) for v in df[x]])
            ax[i, j].set(xlabel=label, ylabel="test AP (%)" if what == "AP" else "success, table4 7 × 2 (%)")
    ax[0, 0].legend(title="dashed: shipped (12,250 steps)", fontsize=8, title_fontsize=8)
    fig.suptitle("ga_grasp learning curves, one run from scratch per point")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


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
    steps = pd.DataFrame([{**r, **closed_loop(args.runs / f"cl_steps_{int(r['steps'])}")}
                          for r in steps.to_dict("records")])
    # The full-data point's closed loop is the 2000-step run of the steps curve.
    scenes = pd.DataFrame([{**r, **closed_loop(args.runs / ("cl_steps_2000" if r["scenes"] == n_full
                                                            else f"cl_scenes_{int(r['scenes'])}"))}
                           for r in scenes.to_dict("records")])
    args.out.mkdir(parents=True, exist_ok=True)
    steps.to_csv(args.out / "learning_curve.csv", index=False, float_format="%.4f")
    scenes.to_csv(args.out / "data_curve.csv", index=False, float_format="%.4f")
    plot(steps, scenes, SHIPPED, args.out / "learning_curves.png")
    print(steps.to_string(index=False))
    print(scenes.to_string(index=False))


if __name__ == "__main__":
    main()
