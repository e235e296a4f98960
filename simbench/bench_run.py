"""``simbench bench run``: episodes/s and attempts/s for 1 vs W workers, local pool vs Ray.

Every configuration plays the same episodes (one suite, detector, scenes × trials) into its
own temporary run directory through :func:`simbench.run.run_benchmark`, so the numbers
include everything a user waits for: worker start (imports, scene builds), the episodes,
the durable store and the table rewrites. Ray's own start (``ray.init``) is timed apart and
left out of its rate, since a cluster is started once for many runs. The table ends with
whether all configurations produced identical tables (less the ``_s`` timing columns).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from simbench.config import load_suite

__all__ = ["BenchRow", "bench_run", "tables_without_timings"]


@dataclass(frozen=True)
class BenchRow:
    backend: str
    workers: int
    episodes: int
    attempts: int
    wall_s: float  # whole run, less the backend start
    startup_s: float  # ray.init (0 for the local pool)
    cpu_s: float  # CPU time of the workers in episodes
    workers_up_s: float  # until every worker was ready (process start, imports, detector)

    @property
    def steady_episodes_per_s(self) -> float:
        """Episodes/s once the workers are up (what a long run converges to)."""
        return self.episodes / max(1e-9, self.wall_s - self.workers_up_s)

    @property
    def cores(self) -> float:
        """Cores the episodes kept busy on average: W on an idle machine, less under contention."""
        return self.cpu_s / self.wall_s

    @property
    def episodes_per_s(self) -> float:
        return self.episodes / self.wall_s

    @property
    def attempts_per_s(self) -> float:
        return self.attempts / self.wall_s


def tables_without_timings(run_dir: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The attempts and episodes tables of a run less the ``_s`` timing columns."""
    att = pd.read_parquet(Path(run_dir) / "attempts.parquet")
    eps = pd.read_parquet(Path(run_dir) / "episodes.parquet")
    return (att[[c for c in att.columns if not c.endswith("_s")]],
            eps[[c for c in eps.columns if not c.endswith("_s")]])


def _one(suite_name: str, detector: str, track: str, scenes: int, trials: int, backend: str, workers: int,
         root: Path) -> tuple[BenchRow, Path]:
    from simbench.progress import Progress
    from simbench.run import RunConfig, RunOptions, run_benchmark

    suite = load_suite(suite_name)
    tracks = tuple(suite.tracks) if track == "all" else (suite.track(track).name,)
    cfg = RunConfig(detector=detector, suite=suite, tracks=tracks, scenes=scenes, trials=trials)
    out = root / f"{backend}-{workers}"
    t0 = time.perf_counter()
    result = run_benchmark(cfg, out, progress=Progress(), options=RunOptions(workers=workers, backend=backend))
    wall = time.perf_counter() - t0 - result.stats.startup_s
    _, eps = tables_without_timings(out)
    return BenchRow(backend, workers, len(eps), int(eps["attempts"].sum()), wall, result.stats.startup_s,
                    result.stats.cpu_s, result.stats.workers_up_s), out


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def bench_run(suite: str, detector: str, track: str, scenes: int, trials: int, workers: int,
              backends: tuple[str, ...] = ("local", "ray")) -> str:
    """Run the configurations and return the table as text."""
    load_before = _load()
    configs = [("local", 1)] + [(b, workers) for b in backends if (b, workers) != ("local", 1)]
    rows: list[BenchRow] = []
    with tempfile.TemporaryDirectory(prefix="simbench-bench-") as tmp:
        outs = []
        for backend, w in configs:
            row, out = _one(suite, detector, track, scenes, trials, backend, w, Path(tmp))
            rows.append(row)
            outs.append(out)
        ref = tables_without_timings(outs[0])
        same = all(all(a.equals(b) for a, b in zip(ref, tables_without_timings(o))) for o in outs[1:])
    base = rows[0].episodes_per_s
    lines = [(f"simbench bench run — suite {suite}, track {track}, detector {detector}, {scenes} scenes × "
              f"{trials} trials ({rows[0].episodes} episodes, {rows[0].attempts} attempts)"),
             (f"  {'backend':<8}{'workers':>8}{'wall s':>9}{'episodes/s':>12}{'attempts/s':>12}{'speed-up':>10}"
              f"{'start s':>9}{'up s':>6}{'steady ep/s':>13}{'speed-up':>10}{'CPU s':>8}{'cores':>7}")]
    steady = rows[0].steady_episodes_per_s
    for r in rows:
        lines.append(f"  {r.backend:<8}{r.workers:>8}{r.wall_s:>9.1f}{r.episodes_per_s:>12.3f}"
                     f"{r.attempts_per_s:>12.3f}{r.episodes_per_s / base:>9.2f}x{r.startup_s:>9.1f}"
                     f"{r.workers_up_s:>6.1f}{r.steady_episodes_per_s:>13.3f}{r.steady_episodes_per_s / steady:>9.2f}x"
                     f"{r.cpu_s:>8.1f}{r.cores:>7.2f}")
    lines.append("  (wall s: the whole run less the backend start; start s: ray.init; up s: until every worker "
                 "was ready; steady: episodes/s after that; CPU s: worker CPU time in episodes; cores: CPU s / "
                 "wall s, W on an idle machine)")
    lines.append(f"  load average before / after: {load_before} / {_load()} on {os.cpu_count()} CPUs")
    lines.append(f"  tables identical across configurations (less _s columns): {'yes' if same else 'NO'}")
    return "\n".join(lines)
