"""Print the README's comparison table from what make_comparison.sh wrote.

    python experiments/readme_table.py

Reads ``results/compare/table4/<detector>/table4.csv`` (the Total rows of each track; the
interval is the episode-bootstrap 95 % interval of the success rate) and
``results/compare/ap/<detector>.json`` (GraspNet AP on the test split), one row per detector.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parents[1] / "results" / "compare"
ORDER = ["oracle", "antipodal", "ga_grasp", "ggcnn", "grconvnet", "locnet", "hudr", "monodepth"]
TRACKS = ["transparent", "general"]


def _closed_loop(det: str) -> dict[str, str]:
    csv = HERE / "table4" / det / "table4.csv"
    if not csv.is_file():
        return {}
    t = pd.read_csv(csv)
    out = {"trials": ""}
    for track in TRACKS:
        total = t["scene"].astype(str) == "Total"
        if "material" in t:  # per-material Total rows follow the track's own Total row
            total &= t["material"].astype(object).fillna("") == ""
        row = t[(t["track"] == track) & total]
        if row.empty:
            continue
        r = row.iloc[0]
        out["trials"] = str(int(r["episodes"]) // 7)
        rate = "—" if pd.isna(r["success_rate"]) else f"{100 * r['success_rate']:.1f} %"
        lo, hi = (r["episode_ci_low"], r["episode_ci_high"]) if "episode_ci_low" in r else (r["ci_low"], r["ci_high"])
        out[f"{track}_success"] = (f"{rate} ({int(r['successes'])}/{int(r['attempts'])}, "
                                   f"CI {100 * lo:.0f}–{100 * hi:.0f})")
        out[f"{track}_completion"] = f"{100 * r['completion_rate']:.1f} %"
        out[f"{track}_declutter"] = f"{100 * r['declutter_rate']:.1f} %"
    return out


def _ap(det: str) -> dict[str, str]:
    path = HERE / "ap" / f"{det}.json"
    if not path.is_file():
        return {}
    return {f"{r['track']}_ap": f"{r['AP']:.2f}" for r in json.loads(path.read_text())}


def main() -> None:
    cols = ["detector", "trials", "transparent success (succ./att., episode 95 % CI)", "compl.", "declutter",
            "AP", "general success (succ./att., episode 95 % CI)", "compl.", "declutter", "AP"]
    print("| " + " | ".join(cols) + " |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|")
    for det in ORDER:
        c, a = _closed_loop(det), _ap(det)
        if not c and not a:
            continue
        cells = [f"`{det}`", c.get("trials", "")]
        for track in TRACKS:
            cells += [c.get(f"{track}_success", ""), c.get(f"{track}_completion", ""),
                      c.get(f"{track}_declutter", ""), a.get(f"{track}_ap", "")]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
