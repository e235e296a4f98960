"""SHA-256 digests of what a run measured, with wall-clock timings removed.

A layout change or a refactor must not change what simbench measures. This script reduces a
run directory (``attempts.parquet``, ``episodes.parquet``) or a ``simbench eval-ap`` JSON to
one digest per file, over everything except timing: parquet columns ending in ``_s`` and JSON
keys ending in ``_s`` (``detect_s``, ``wall_s``...). Rows are sorted by their key columns so
that worker scheduling order does not matter. Floats are written with ``repr`` precision, so
a one-ulp change shows.

    python experiments/behaviour_digest.py RUN_DIR_OR_AP_JSON ...
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import pandas as pd

KEYS = {"attempts": ["track", "scene", "trial", "attempt"], "episodes": ["track", "scene", "trial"]}


def frame_digest(path: Path, keys: list[str]) -> str:
    df = pd.read_parquet(path)
    df = df[[c for c in df.columns if not c.endswith("_s")]]
    df = df.sort_values(keys, kind="stable").reset_index(drop=True)
    text = df.to_csv(index=False, float_format="%.17g")
    return hashlib.sha256(text.encode()).hexdigest()


def _drop_timing(obj):
    if isinstance(obj, dict):
        return {k: _drop_timing(v) for k, v in obj.items() if not str(k).endswith("_s")}
    if isinstance(obj, list):
        return [_drop_timing(v) for v in obj]
    return obj


def json_digest(path: Path) -> str:
    data = _drop_timing(json.loads(path.read_text()))
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def main(argv: list[str]) -> int:
    for arg in argv:
        p = Path(arg)
        if p.is_dir():
            for name, keys in KEYS.items():
                print(f"{frame_digest(p / f'{name}.parquet', keys)}  {p}/{name}.parquet")
        else:
            print(f"{json_digest(p)}  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
