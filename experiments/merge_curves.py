"""Merge the per-lane CSVs of ``experiments.learning_curve`` runs into one curve and its plot.

    python -m experiments.merge_curves MODEL OUT.csv LANE.csv [LANE.csv ...]

Lanes are runs of ``python -m experiments.learning_curve`` with one ``--out`` per point (a
model whose cosine schedule spans ``--steps``), each writing its own CSV; the merged rows are
sorted by steps and plotted next to ``OUT.csv`` as by the single-run script.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from experiments.learning_curve import plot


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 3:
        sys.exit("usage: python -m experiments.merge_curves MODEL OUT.csv LANE.csv [LANE.csv ...]")
    model, out, lanes = argv[0], Path(argv[1]), [Path(p) for p in argv[2:]]
    df = pd.concat([pd.read_csv(p) for p in lanes]).sort_values("steps").drop_duplicates("steps", keep="last")
    out.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(out, index=False, float_format="%.4f")
    plot(df, out.with_suffix(".png"), model)
    print(df.to_string(index=False))


if __name__ == "__main__":
    main()
