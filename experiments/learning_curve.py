"""Learning curve of a trainable detector: train in stages, score test AP after each stage.

    python -m experiments.learning_curve --model ggcnn --data data/table4-train \\
        --test data/table4-test --steps 200,400,800,1600,3200 --out runs/curve/ggcnn \\
        --csv results/ggcnn/learning_curve.csv

Each stage runs ``simbench train MODEL --data DATA --out OUT --steps S`` (it resumes from
``OUT``, so the stages are one training run), keeps ``OUT/model.pt`` as ``OUT/model_S.pt``
and scores it by GraspNet AP on the test split of ``--test`` (the first ``--views``
views of each; :func:`simbench.evaluation.ap.evaluate_dataset`). One CSV row per stage:
steps, training wall seconds so far, the mean training loss of the stage's last 20 steps,
and AP per track; the plot of both against steps is written next to the CSV (``.png``).
A model has converged when its test AP stops rising from one doubling of the steps to the
next. Extra ``simbench train`` flags go after ``--`` (e.g. ``-- --batch-size 8``).

Staging is one run only for a constant learning rate (``ggcnn``, ``grconvnet``): a model whose
schedule spans ``--steps`` (``locnet``'s and ``monodepth``'s cosine decay) needs one ``--out``
per point, each trained to its own step count.
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.evaluation.ap import evaluate_dataset


def train_stage(model: str, data: Path, out: Path, steps: int, extra: list[str]) -> None:
    cmd = [sys.executable, "-m", "simbench.cli", "train", model, "--data", str(data), "--out", str(out),
           "--steps", str(steps), "--quiet", *extra]
    subprocess.run(cmd, check=True)


def stage_row(model: str, out: Path, steps: int, test: Path, views: int) -> dict[str, float]:
    log = pd.read_csv(out / "train_log.csv")
    row: dict[str, float] = {"steps": steps, "train_wall_s": float(log["wall_s"].sum()),
                             "train_loss_last20": float(log["loss"].tail(20).mean())}
    kept = out / f"model_{steps}.pt"
    shutil.copyfile(out / "model.pt", kept)
    for r in evaluate_dataset(f"{model}[weights={kept}]", test, split="test", max_views=views):
        row[f"AP_{r.track}"] = r.ap()
    return row


def plot(df: pd.DataFrame, path: Path, model: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    for col in [c for c in df.columns if c.startswith("AP_")]:
        ax[0].plot(df.steps, df[col], marker="o", label=col[3:])
    ax[0].set(xscale="log", xlabel="training steps", ylabel="test AP (%)", title=f"{model}: test AP")
    ax[0].legend()
    ax[1].plot(df.steps, df.train_loss_last20, marker="o", color="k")
    ax[1].set(xscale="log", xlabel="training steps", ylabel="loss (mean of last 20 steps)", title="training loss")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def curve_parser(doc: str, argv: list[str] | None) -> tuple[argparse.ArgumentParser, list[str], list[str]]:
    """The options every curve script shares, plus its argv split at ``--``: (parser, own
    arguments, extra ``simbench train`` flags)."""
    argv = sys.argv[1:] if argv is None else argv
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--model", required=True, help="a `simbench train` model: ggcnn, grconvnet, locnet, ...")
    ap.add_argument("--data", type=Path, required=True, help="training dataset (its train split)")
    ap.add_argument("--test", type=Path, required=True, help="dataset whose test split scores each model")
    ap.add_argument("--views", type=int, default=4, help="views per test scene (default 4)")
    return ap, argv, extra


def main(argv: list[str] | None = None) -> None:
    ap, argv, extra = curve_parser(__doc__, argv)
    ap.add_argument("--steps", required=True, help="comma list of cumulative step counts")
    ap.add_argument("--out", type=Path, required=True, help="training run folder (resumed)")
    ap.add_argument("--csv", type=Path, required=True)
    args = ap.parse_args(argv)
    rows = pd.read_csv(args.csv).to_dict("records") if args.csv.is_file() else []
    done = {int(r["steps"]) for r in rows}
    for steps in sorted(int(s) for s in args.steps.split(",")):
        if steps in done:
            continue
        train_stage(args.model, args.data, args.out, steps, extra)
        rows.append(stage_row(args.model, args.out, steps, args.test, args.views))
        df = pd.DataFrame(rows).sort_values("steps")
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        df.to_csv(args.csv, index=False, float_format="%.4f")
        plot(df, args.csv.with_suffix(".png"), args.model)
        print(df.tail(1).to_string(index=False), flush=True)


if __name__ == "__main__":
    main()
