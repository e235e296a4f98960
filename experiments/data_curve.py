"""Learning curve against the amount of training data: one training run per subset, test AP of each.

    python -m experiments.data_curve --model ggcnn --data data/table4-train \\
        --test data/table4-test --scenes 10,20,39 --steps 800 --out runs/data_curve/ggcnn \\
        --csv results/ggcnn/data_curve.csv

For each N of ``--scenes`` the first N training scenes of every track of ``--data`` become a
dataset of their own (``OUT/data_N``: the same files, linked, with a split that lists only
them), and ``simbench train MODEL --data OUT/data_N --out OUT/scenes_N --steps S`` trains on
it from scratch with the same recipe (up to ``--jobs`` runs at once, one thread each). Each
model is then scored by GraspNet AP on the test split of ``--test``, as in
:mod:`experiments.learning_curve`. One CSV row per N (scenes per track, training views,
training wall seconds, last-20-step loss, AP per track) and a plot beside it. If AP still
rises from one N to the next at a fixed step count, more data is the resource that helps.
Extra ``simbench train`` flags go after ``--``.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

from experiments.learning_curve import curve_parser, stage_row


def subset_dataset(src: Path, dst: Path, n: int) -> int:
    """``dst``: ``src`` restricted to the first ``n`` train scenes per track; returns its view count."""
    dst.mkdir(parents=True, exist_ok=True)
    split = json.loads((src / "split.json").read_text())
    for entry in src.iterdir():
        if entry.name != "split.json" and not (dst / entry.name).exists():
            (dst / entry.name).symlink_to(entry.resolve())
    views = 0
    for track, parts in split.items():
        if isinstance(parts, dict):
            parts["train"] = sorted(parts.get("train", []))[:n]
            views += sum(len(list((src / track / f"scene_{s:04d}").glob("view_*")))
                         for s in parts["train"])
    split["rule"] = f"the first {n} train scenes per track of {src}"
    (dst / "split.json").write_text(json.dumps(split, indent=1))
    return views


def plot(df: pd.DataFrame, path: Path, model: str, steps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.8, 3.4))
    for col in [c for c in df.columns if c.startswith("AP_")]:
        ax.plot(df.scenes, df[col], marker="o", label=col[3:])
    ax.set_xscale("log", base=2)  # the subsets double
    ax.set_xticks(df.scenes, [str(n) for n in df.scenes])
    ax.set(xlabel="training scenes per track", ylabel="test AP (%)",
           title=f"{model}: test AP at {steps} steps")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> None:
    ap, argv, extra = curve_parser(__doc__, argv)
    ap.add_argument("--scenes", required=True, help="comma list of training scenes per track")
    ap.add_argument("--steps", type=int, required=True, help="optimiser steps of every run")
    ap.add_argument("--jobs", type=int, default=2, help="training runs at once (default 2)")
    ap.add_argument("--out", type=Path, required=True, help="folder for the subsets and runs (resumed)")
    ap.add_argument("--csv", type=Path, required=True)
    args = ap.parse_args(argv)
    rows = pd.read_csv(args.csv).to_dict("records") if args.csv.is_file() else []
    todo = sorted({int(s) for s in args.scenes.split(",")} - {int(r["scenes"]) for r in rows})
    views = {n: subset_dataset(args.data, args.out / f"data_{n}", n) for n in todo}
    runs: dict[int, subprocess.Popen[bytes]] = {}
    for n in todo:
        while sum(p.poll() is None for p in runs.values()) >= args.jobs:
            next(p for p in runs.values() if p.poll() is None).wait()
        cmd = [sys.executable, "-m", "simbench.cli", "train", args.model, "--data", str(args.out / f"data_{n}"),
               "--out", str(args.out / f"scenes_{n}"), "--steps", str(args.steps), "--quiet", *extra]
        runs[n] = subprocess.Popen(cmd)
    failed = [n for n, p in runs.items() if p.wait() != 0]
    if failed:
        sys.exit(f"training failed for scenes {failed}: rerun to resume")
    for n in todo:
        row = {"scenes": n, "train_views": views[n],
               **stage_row(args.model, args.out / f"scenes_{n}", args.steps, args.test, args.views)}
        rows.append(row)
    df = pd.DataFrame(rows).sort_values("scenes")
    args.csv.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.csv, index=False, float_format="%.4f")
    plot(df, args.csv.with_suffix(".png"), args.model, args.steps)
    print(df.to_string(index=False), flush=True)


if __name__ == "__main__":
    main()
