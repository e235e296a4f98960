"""Where a detector's closed-loop attempts fail: outcome × object family × material, and
outcome against the executed grasp's geometry (attempts.parquet's grasp columns).

    python experiments/grasp_failures.py RUN [RUN ...] [--track general] [--out FILE.md]
    python experiments/grasp_failures.py RUN --gallery OUT.jpg --where "tilt_deg <= 5 and outcome != 'success'"

For each run: a table of outcomes per (track, family) of the grasp's target, tables of
outcomes per bin of ``grasp_depth``, ``below_top_mm`` (the pad centre's depth below the
target's top) and ``tilt_deg``, and the success rate per family of vertical (tilt ≤ 5°) and
tilted approaches. Families come from the suite's scene generator (the run's suite, scenes and
tracks). Markdown to stdout or ``--out``. ``--gallery`` instead draws the attempt thumbnails
of the grasps matching ``--where`` (a pandas query over attempts.parquet) into one JPEG.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from simbench.evaluation.tables import read_attempts
from simbench.harness.thumbnail import thumbnail_path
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
        if col not in a or a[col].isna().all():   # runs made before the grasp columns
            continue
        binned = pd.cut(a[col], edges)
        tab = pd.crosstab([a.track, binned], a.outcome)
        tab["success rate"] = (tab.get("success", 0) / tab.sum(axis=1)).round(3)
        lines += [f"### by {label}", "", markdown(tab), ""]
    if "tilt_deg" in a and a.tilt_deg.notna().any():
        approach = np.where(a.tilt_deg <= 5.0, "vertical (tilt <= 5 deg)", "tilted")
        rate = pd.crosstab([a.track, a.family], approach, values=a.outcome == "success", aggfunc="mean").round(2)
        count = pd.crosstab([a.track, a.family], approach)
        tab = rate.astype(str) + " (" + count.astype(str) + ")"
        lines += ["### success rate (attempts) by family and approach", "", markdown(tab), ""]
    return "\n".join(lines)


def gallery(run: Path, where: str, out: Path, n: int = 12) -> int:
    """A JPEG grid of the attempt thumbnails (two per row) of the first ``n`` executed grasps
    of ``run`` matching the pandas query ``where``, each labelled; returns how many matched."""
    a = read_attempts(run / "attempts.parquet")
    a = a[a.score.notna()].query(where)
    tiles = []
    for r in a.head(n).itertuples(index=False):
        im = cv2.imread(str(thumbnail_path(run, (r.track, int(r.scene), int(r.trial)), int(r.attempt))))
        if im is None:
            continue
        im = cv2.resize(im, (640, 240))
        label = f"{r.track} s{int(r.scene)} t{int(r.trial)} a{int(r.attempt)}: {r.outcome}, w {1e3 * r.width:.0f} mm"
        cv2.putText(im, label, (6, 232), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1, cv2.LINE_AA)
        tiles.append(im)
    if len(tiles) % 2:
        tiles.append(np.zeros_like(tiles[0]))
    if tiles:
        cv2.imwrite(str(out), np.vstack([np.hstack(tiles[i:i + 2]) for i in range(0, len(tiles), 2)]),
                    [cv2.IMWRITE_JPEG_QUALITY, 85])
    return len(a)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--track", default=None)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--gallery", type=Path, default=None,
                    help="write the thumbnails of the first run's grasps matching --where to this JPEG")
    ap.add_argument("--where", default="outcome != 'success'", help="pandas query over attempts.parquet")
    args = ap.parse_args()
    if args.gallery:
        print(f"{gallery(args.runs[0], args.where, args.gallery)} attempts match; wrote {args.gallery}")
        return
    text = "\n".join(tables(r, args.track) for r in args.runs)
    if args.out:
        args.out.write_text(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
