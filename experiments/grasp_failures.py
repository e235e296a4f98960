"""Where a detector's closed-loop attempts fail: outcome × object family × material, and
outcome against the executed grasp's geometry (attempts.parquet's grasp columns).

    python experiments/grasp_failures.py RUN [RUN ...] [--track general] [--out FILE.md]

For each run: a table of outcomes per (track, family) of the grasp's target, and tables of
outcomes per bin of ``grasp_depth``, ``below_top_mm`` (the pad centre's depth below the
target's top) and ``tilt_deg``. Families come from the suite's scene generator (the run's
suite, scenes and tracks). Markdown to stdout or ``--out``.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from simbench.evaluation.tables import read_attempts
from simbench.world.scene import scene_assets
from simbench.world.suite import load_suite

BINS = {
    "grasp_depth": ([0.0, 0.011, 0.021, 0.031, 0.041, 0.1], "grasp depth (m)"),
    "below_top_mm": ([-200, 0, 5, 10, 20, 40, 200], "pad centre below the target's top (mm)"),
    "tilt_deg": ([-1, 5, 20, 35, 90], "approach tilt from vertical (deg)"),
}


def markdown(tab: pd.DataFrame) -> str:
    """A crosstab as a markdown table (index levels first)."""
    flat = tab.reset_index()
    head = [" / ".join(str(x) for x in c if str(x)) if isinstance(c, tuple) else str(c) for c in flat.columns]
    rows = [["" if pd.isna(v) else str(v) for v in r] for r in flat.itertuples(index=False)]
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                     + ["| " + " | ".join(r) + " |" for r in rows])


def families(suite_ref: str, keys: pd.DataFrame) -> dict[tuple[str, int, str], str]:
    suite = load_suite(suite_ref)
    out = {}
    for track, scene in keys[["track", "scene"]].drop_duplicates().itertuples(index=False):
        for a in scene_assets(suite, track, int(scene)):
            out[(track, int(scene), a.name)] = a.family
    return out


def tables(run: Path, track: str | None) -> str:
    manifest = json.loads((run / "manifest.json").read_text())
    a = read_attempts(run / "attempts.parquet")
    a = a[a.score.notna()]   # executed grasps only
    if track:
        a = a[a.track == track]
    source = Path(manifest["suite"].get("source", ""))
    fam = families(str(source) if source.is_file() else manifest["suite"]["name"], a)
    a = a.assign(family=[fam.get((t, int(s), o), "?") for t, s, o in zip(a.track, a.scene, a.target)])
    lines = [f"## {run.name} ({manifest['detector']}), {len(a)} executed grasps", ""]
    tab = pd.crosstab([a.track, a.family], a.outcome, margins=True, margins_name="all")
    lines += [markdown(tab), ""]
    for col, (edges, label) in BINS.items():
        if a[col].isna().all():
            continue
        binned = pd.cut(a[col], edges)
        tab = pd.crosstab([a.track, binned], a.outcome)
        tab["success rate"] = (tab.get("success", 0) / tab.sum(axis=1)).round(3)
        lines += [f"### by {label}", "", markdown(tab), ""]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--track", default=None)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    text = "\n".join(tables(r, args.track) for r in args.runs)
    if args.out:
        args.out.write_text(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
