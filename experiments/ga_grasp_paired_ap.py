"""Paired AP differences between detectors of one `simbench eval-ap --out FILE.json` run.

Every detector of the file saw the same views, so per track the difference of two detectors'
AP is the mean of their per-view differences (``view_AP``); its 95 % interval comes from a
bootstrap over views (10,000 resamples, seed 0). The interval covers the choice of test
views, not training noise (another training seed can move a network's AP further).

    python experiments/ga_grasp_paired_ap.py FILE.json [MORE.json ...] [REFERENCE]

Default reference: the first detector. Several files are joined (they must hold the same views
in the same order: the same dataset and ``--max-scenes`` / ``--max-views``).
"""
from __future__ import annotations

import json
import sys

import numpy as np


def main(paths: list[str], reference: str | None = None) -> None:
    rows = [r for path in paths for r in json.load(open(path))]
    ref = reference or rows[0]["detector"]
    rng = np.random.default_rng(0)
    for track in dict.fromkeys(r["track"] for r in rows):
        by = {r["detector"]: np.asarray(r["view_AP"]) for r in rows if r["track"] == track}
        base = by[ref]
        idx = rng.integers(len(base), size=(10000, len(base)))
        print(f"{track} ({len(base)} views), AP minus {ref} ({base.mean():.2f}):")
        for det, v in by.items():
            if det == ref:
                continue
            d = v - base
            lo, hi = np.percentile(d[idx].mean(axis=1), [2.5, 97.5])
            print(f"  {det:<60} {v.mean():6.2f}  {d.mean():+6.2f}  [{lo:+.2f}, {hi:+.2f}]")


if __name__ == "__main__":
    files = [a for a in sys.argv[1:] if a.endswith(".json")]
    refs = [a for a in sys.argv[1:] if not a.endswith(".json")]
    main(files, refs[0] if refs else None)
