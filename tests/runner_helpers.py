"""Shared by the runner tests: the tiny suite, the reference run (computed once per session),
and table comparison less the ``_s`` timing columns."""

from __future__ import annotations

import atexit
import functools
import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.runtime.progress import Progress
from simbench.runtime.run import RunConfig, RunOptions, RunResult, run_benchmark
from simbench.world.suite import load_suite

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TINY_SUITE = """
[suite]
name = "tiny"
[protocol]
max_attempts_factor = 1.0
[tracks.general]
objects = [2, 2]
materials = { general = 1.0 }
"""
DETECTOR = "my_detector:TopDownCentre"  # the README plug-in: cheap and deterministic


def write_suite(folder: Path, text: str = TINY_SUITE, name: str = "tiny.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def tiny_config(suite_path: Path, detector: str = DETECTOR, scenes: int = 2, trials: int = 2, seed: int = 0,
                detect_timeout: float | None = 30.0) -> RunConfig:
    suite = load_suite(suite_path)
    return RunConfig(detector=detector, suite=suite, tracks=tuple(suite.tracks), scenes=scenes, trials=trials,
                     seed=seed, detect_timeout=detect_timeout, suite_toml=suite_path.read_text())


def run(cfg: RunConfig, out: Path, **options: object) -> RunResult:
    if str(EXAMPLES) not in sys.path:
        sys.path.insert(0, str(EXAMPLES))
    return run_benchmark(cfg, out, progress=Progress(), options=RunOptions(**options))  # type: ignore[arg-type]


@functools.lru_cache(maxsize=1)
def reference_result() -> RunResult:
    """2 scenes × 2 trials of the tiny suite on one local worker (shared by the test files)."""
    root = Path(tempfile.mkdtemp(prefix="simbench-ref-"))
    atexit.register(shutil.rmtree, root, True)
    return run(tiny_config(write_suite(root)), root / "ref", workers=1)


def reference_run() -> Path:
    return reference_result().out


def tables(run_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Attempts and episodes tables less the ``_s`` timing columns."""
    att = pd.read_parquet(run_dir / "attempts.parquet")
    eps = pd.read_parquet(run_dir / "episodes.parquet")
    return (att[[c for c in att.columns if not c.endswith("_s")]],
            eps[[c for c in eps.columns if not c.endswith("_s")]])


def assert_same_tables(a: Path, b: Path) -> None:
    for x, y in zip(tables(a), tables(b)):
        pd.testing.assert_frame_equal(x, y)
