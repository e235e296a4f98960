"""``simbench bench run``: episodes/s and attempts/s for 1 vs W workers, local pool vs Ray.

Every configuration plays the same episodes (one suite, detector, scenes × trials) into its
own temporary run directory through :func:`simbench.runtime.run.run_benchmark`, so the numbers
include everything a user waits for: worker start (imports, scene builds), the episodes,
the durable store and the table rewrites. Ray's own start and stop (``ray.init``,
``ray.shutdown``; about 2–3 s and 1.4 s here) are timed apart and left out of its rate, since a
cluster is started once for many runs. The table ends with
whether all configurations produced identical tables (less the ``_s`` timing columns).
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from simbench.world.suite import load_suite

__all__ = ["BenchRow", "bench_run", "tables_without_timings"]


@dataclass(frozen=True)
class BenchRow:
    backend: str
    workers: int
    episodes: int
    attempts: int
    wall_s: float  # whole run, less the backend start and stop
    startup_s: float  # ray.init (0 for the local pool)
    stop_s: float  # ray.shutdown (0 for the local pool)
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
    from simbench.runtime.progress import Progress
    from simbench.runtime.run import RunConfig, RunOptions, run_benchmark

    suite = load_suite(suite_name)
    tracks = tuple(suite.tracks) if track == "all" else (suite.track(track).name,)
    cfg = RunConfig(detector=detector, suite=suite, tracks=tracks, scenes=scenes, trials=trials)
    out = root / f"{backend}-{workers}"
    t0 = time.perf_counter()
    result = run_benchmark(cfg, out, progress=Progress(), options=RunOptions(workers=workers, backend=backend))
    st = result.stats
    wall = time.perf_counter() - t0 - st.startup_s - st.stop_s
    _, eps = tables_without_timings(out)
    return BenchRow(backend, workers, len(eps), int(eps["attempts"].sum()), wall, st.startup_s, st.stop_s,
                    st.cpu_s, st.workers_up_s), out


def _load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def _median_row(runs: list[BenchRow]) -> BenchRow:
    """The repetition with the median wall time (odd counts: the middle one; even: the lower)."""
    return sorted(runs, key=lambda r: r.wall_s)[(len(runs) - 1) // 2]


def bench_run(suite: str, detector: str, track: str, scenes: int, trials: int, workers: int,
              backends: tuple[str, ...] = ("local", "ray"), repeats: int = 1) -> str:
    """Run the configurations ``repeats`` times, interleaved, and return the table as text.

    Rounds are interleaved (1 worker, W workers, Ray, then again) so that a slow spell of a
    shared machine hits every configuration alike; each row is the repetition with the median
    wall time, and the wall range over repetitions is shown beside it.
    """
    load_before = _load()
    configs = [("local", 1)] + [(b, workers) for b in backends if (b, workers) != ("local", 1)]
    runs: dict[tuple[str, int], list[BenchRow]] = {c: [] for c in configs}
    with tempfile.TemporaryDirectory(prefix="simbench-bench-") as tmp:
        outs = []
        for rep in range(repeats):
            for backend, w in configs:
                row, out = _one(suite, detector, track, scenes, trials, backend, w, Path(tmp) / f"r{rep}")
                runs[(backend, w)].append(row)
                outs.append(out)
        ref = tables_without_timings(outs[0])
        same = all(all(a.equals(b) for a, b in zip(ref, tables_without_timings(o))) for o in outs[1:])
    rows = [_median_row(runs[c]) for c in configs]
    base = rows[0].episodes_per_s
    lines = [(f"simbench bench run — suite {suite}, track {track}, detector {detector}, {scenes} scenes × "
              f"{trials} trials ({rows[0].episodes} episodes, {rows[0].attempts} attempts), "
              f"{repeats} interleaved repetition(s), median shown"),
             (f"  {'backend':<8}{'workers':>8}{'wall s':>9}{'range s':>13}{'episodes/s':>12}{'attempts/s':>12}"
              f"{'speed-up':>10}{'start s':>9}{'stop s':>8}{'up s':>6}{'steady ep/s':>13}{'speed-up':>10}{'CPU s':>8}"
              f"{'cores':>7}")]
    steady = rows[0].steady_episodes_per_s
    for c, r in zip(configs, rows):
        walls = [x.wall_s for x in runs[c]]
        span = f"{min(walls):.1f}-{max(walls):.1f}"
        lines.append(f"  {r.backend:<8}{r.workers:>8}{r.wall_s:>9.1f}{span:>13}{r.episodes_per_s:>12.3f}"
                     f"{r.attempts_per_s:>12.3f}{r.episodes_per_s / base:>9.2f}x{r.startup_s:>9.1f}"
                     f"{r.stop_s:>8.1f}{r.workers_up_s:>6.1f}{r.steady_episodes_per_s:>13.3f}{r.steady_episodes_per_s / steady:>9.2f}x"
                     f"{r.cpu_s:>8.1f}{r.cores:>7.2f}")
    lines.append("  (wall s: the whole run less the backend start and stop; range: min-max wall over repetitions; "
                 "start s / stop s: ray.init / ray.shutdown; up s: until every worker was ready; steady: episodes/s after that; CPU s: worker CPU "
                 "time in episodes; cores: CPU s / wall s, W on an idle machine)")
    lines.append(f"  load average before / after: {load_before} / {_load()} on {os.cpu_count()} CPUs")
    lines.append(f"  tables identical across configurations and repetitions (less _s columns): "
                 f"{'yes' if same else 'NO'}")
    return "\n".join(lines)
