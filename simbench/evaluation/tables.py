"""Records as pandas tables and parquet files, with the fixed column order and dtypes of
:data:`~simbench.api.records.ATTEMPT_SCHEMA` and :data:`~simbench.api.records.EPISODE_SCHEMA`.

:func:`attempts_frame` / :func:`episodes_frame` build the tables from records and the
``read_*`` functions load ``attempts.parquet`` / ``episodes.parquet``; both always return the
schema's order and dtypes (extra columns of a newer writer are kept at the end).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import asdict
from typing import Any, Union

import pandas as pd

from simbench.api.records import (
    ATTEMPT_REQUIRED,
    ATTEMPT_SCHEMA,
    EPISODE_REQUIRED,
    EPISODE_SCHEMA,
    AttemptRecord,
    EpisodeRecord,
)

__all__ = ["attempts_frame", "episodes_frame", "read_attempts", "read_episodes", "write_parquet"]

PathLike = Union[str, "os.PathLike[str]"]


def _conform(df: pd.DataFrame, schema: Mapping[str, str], required: Iterable[str],
             what: str) -> pd.DataFrame:
    """Known columns first in schema order with schema dtypes, extra columns after."""
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise ValueError(f"{what} table lacks columns: {', '.join(missing)}")
    known = [c for c in schema if c in df.columns]
    extra = [c for c in df.columns if c not in schema]
    out = df.loc[:, known + extra].copy()
    for c in known:  # strings stay plain Python str in an object column on any pandas
        dtype = schema[c]
        out[c] = out[c].astype(str).astype(object) if dtype == "object" else out[c].astype(dtype)
    return out.reset_index(drop=True)



def _frame(records: Iterable[Any], schema: Mapping[str, str], required: Iterable[str],
           what: str) -> pd.DataFrame:
    rows = [asdict(r) for r in records]
    df = pd.DataFrame(rows, columns=list(schema)) if rows else pd.DataFrame(
        {c: pd.Series(dtype=t) for c, t in schema.items()})
    return _conform(df, schema, required, what)



def attempts_frame(records: Iterable[AttemptRecord]) -> pd.DataFrame:
    """DataFrame of attempt records, columns/dtypes as :data:`ATTEMPT_SCHEMA` (empty ok)."""
    return _frame(records, ATTEMPT_SCHEMA, ATTEMPT_REQUIRED, "attempts")



def episodes_frame(records: Iterable[EpisodeRecord]) -> pd.DataFrame:
    """DataFrame of episode records, columns/dtypes as :data:`EPISODE_SCHEMA` (empty ok)."""
    return _frame(records, EPISODE_SCHEMA, EPISODE_REQUIRED, "episodes")



def write_parquet(df: pd.DataFrame, path: PathLike) -> None:
    """Write a records DataFrame to parquet (pyarrow, no index)."""
    df.to_parquet(path, engine="pyarrow", index=False)



def read_attempts(path: PathLike) -> pd.DataFrame:
    """Read ``attempts.parquet``; checks the required columns and restores order/dtypes."""
    return _conform(pd.read_parquet(path, engine="pyarrow"), ATTEMPT_SCHEMA, ATTEMPT_REQUIRED,
                    "attempts")



def read_episodes(path: PathLike) -> pd.DataFrame:
    """Read ``episodes.parquet``; checks the required columns and restores order/dtypes."""
    return _conform(pd.read_parquet(path, engine="pyarrow"), EPISODE_SCHEMA, EPISODE_REQUIRED,
                    "episodes")
