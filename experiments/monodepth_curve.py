"""monodepth's learning curve: test depth error, test AP and closed-loop success against steps.

    python -m experiments.monodepth_curve RUNS_DIR [--test data/table4-test] [--out results/monodepth]

``RUNS_DIR/s{S}`` are ``simbench train monodepth --data data/table4-train --out RUNS_DIR/s{S}
--steps S`` runs, one from scratch per point (the cosine schedule spans a run's ``--steps``).
Per point:

- the training loss (mean of the last 50 steps) and the training wall seconds;
- depth error on the test split (``--max-views`` views spread over both tracks,
  :func:`simbench.detectors.monodepth.evaluate.evaluate`): AbsRel and the share of pixels
  within 1 cm, on opaque-object and transparent-object pixels, of the refined depth the
  detector gets;
- GraspNet AP on the test split (first ``--views`` views per scene, the README's protocol);
- where ``RUNS_DIR/cl_s{S}`` holds a ``simbench run`` of ``monodepth[weights=...]``: its
  success and completion per track.

Writes ``learning_curve.csv`` and ``learning_curve.png`` under ``--out``. A point already in
the CSV is not measured again; its closed-loop columns are read afresh on every call.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from experiments.ga_grasp_curves import closed_loop
from simbench.detectors.monodepth.evaluate import evaluate
from simbench.evaluation.ap import evaluate_dataset


def point_row(run: Path, test: Path, depth_views: int, ap_views: int) -> dict[str, float]:
    """The measures of one training run folder (module doc)."""
    log = pd.read_csv(run / "train_log.csv")
    row: dict[str, float] = {"steps": int(log["step"].max()), "train_wall_s": float(log["wall_s"].sum()),
                             "train_loss_last50": float(log["loss"].tail(50).mean())}
    res = evaluate(test, run / "model.pt", "test", max_views=depth_views)
    for region, key in (("opaque objects", "opaque"), ("transparent", "transparent")):
        r = res.stats[("monodepth", region)].row()
        row[f"absrel_{key}"] = r["AbsRel"]
        row[f"within1cm_{key}"] = r["<=1cm"]
    for t in evaluate_dataset(f"monodepth[weights={run / 'model.pt'}]", test, split="test", max_views=ap_views):
        row[f"AP_{t.track}"] = t.ap()
    return row


def plot(df: pd.DataFrame, path: Path) -> None:
    """Depth error, AP and (where runs exist) closed-loop success against steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    closed = any(c.startswith("success_") for c in df.columns)  # a panel only where runs exist
    fig, ax = plt.subplots(1, 3 if closed else 2, figsize=(12 if closed else 8, 3.6))
    colours = {"transparent": "tab:blue", "general": "tab:orange", "opaque": "tab:orange"}
    for key in ("opaque", "transparent"):
        ax[0].plot(df.steps, df[f"absrel_{key}"], marker="o", color=colours[key], label=f"{key} objects")
    ax[0].set(ylabel="test AbsRel on object pixels", title="depth error")
    for i, what in ((1, "AP"), (2, "success"))[:len(ax) - 1]:
        for track in ("transparent", "general"):
            col = f"{what}_{track}"
            if col in df:
                ax[i].plot(df.steps, df[col], marker="o", color=colours[track], label=track)
        ax[i].set(ylabel="test AP (%)" if what == "AP" else "success, table4 (%)",
                  title="grasp AP" if what == "AP" else "closed loop")
    for a in ax:
        a.set_xscale("log", base=2)
        a.set_xticks(df.steps, [str(int(v)) for v in df.steps])
        a.set_xlabel("training steps (one run per point)")
        a.legend(fontsize=8)
    fig.suptitle("monodepth learning curve (data/table4-train, 39 scenes per track)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path)
    ap.add_argument("--test", type=Path, default=Path("data/table4-test"))
    ap.add_argument("--out", type=Path, default=Path("results/monodepth"))
    ap.add_argument("--max-views", type=int, default=64, help="test views for the depth error (default 64)")
    ap.add_argument("--views", type=int, default=4, help="views per test scene for AP (default 4)")
    args = ap.parse_args()
    csv = args.out / "learning_curve.csv"
    rows = pd.read_csv(csv).to_dict("records") if csv.is_file() else []
    done = {int(r["steps"]) for r in rows}
    runs = [p for p in args.runs.glob("s[0-9]*") if p.is_dir() and p.name[1:].isdigit()]
    for run in sorted(runs, key=lambda p: int(p.name[1:])):
        if not (run / "model.pt").is_file() or int(run.name[1:]) in done:
            continue
        rows.append(point_row(run, args.test, args.max_views, args.views))
        df = pd.DataFrame(rows).sort_values("steps")
        args.out.mkdir(parents=True, exist_ok=True)
        df.to_csv(csv, index=False, float_format="%.4f")
        print(df.tail(1).to_string(index=False), flush=True)
    cl = [{k: v for k, v in r.items() if not k.startswith(("success_", "completion_"))}
          | closed_loop(args.runs / f"cl_s{int(r['steps'])}") for r in rows]
    df = pd.DataFrame(cl).sort_values("steps")
    df.to_csv(csv, index=False, float_format="%.4f")
    plot(df, args.out / "learning_curve.png")
    print(df.to_string(index=False))


if __name__ == "__main__":
    main()
