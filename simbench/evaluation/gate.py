"""The CI regression gate: ``simbench baseline`` writes one, ``simbench check`` tests a run.

A baseline (format ``simbench-baseline/2``) is a small JSON file: per track the pooled counts
of a run, or of several runs of one configuration with different seeds — successes and
counted attempts (the success-rate denominator of :mod:`simbench.evaluation.metrics`), episodes,
cleared episodes, objects placed by a grasp, objects presented, sim_error episodes — plus
the configuration it came from.

``check`` fails a run when, on any track of the baseline, one of four one-sided tests finds
the run significantly *below* the baseline:

- success rate   ``successes / attempts``  — Fisher exact (:func:`simbench.evaluation.metrics.drop_gate`);
- attempts per episode ``attempts / episodes`` — conditional test of two Poisson rates
  (:func:`attempts_rate_drop_test`);
- completion     ``cleared / episodes``    — Fisher exact;
- declutter      ``placed / objects``      — Fisher exact.

The success rate alone can be gamed: a detector that abstains (``no_grasp``, not a counted
attempt) on its hard scenes keeps its rate and loses episodes, so the gate also tests how
many attempts it makes per episode and what the episodes achieve. Each test runs at
``alpha / (4 m)`` for m tracks (Bonferroni over the 4 m tests): the tests are dependent in
unknown ways (a drop in success rate drags completion and declutter along), and Bonferroni
bounds the chance that an unchanged detector fails *any* of them by ``alpha`` whatever the
dependence.

Independent of statistics, ``check`` fails a run with any ``sim_error`` (an episode that
ended in one or an attempt with that outcome: the physics diverged, so the run's numbers
are not the detector's) and a run that is incomplete (failed or missing episodes): a gate
that passes on half the evidence is no gate.

The tests treat attempts, episodes and objects as independent; attempts and objects of one
episode share a scene, so the real false-alarm rate can differ from the nominal one. It is
measured with A/A runs (same detector and configuration, other seeds; see
results/baselines/README.md) rather than assumed.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scipy.stats import binom

from simbench.evaluation.metrics import GateResult, counted_attempts, drop_gate
from simbench.evaluation.tables import read_attempts, read_episodes
from simbench.resources import package_path

__all__ = [
    "CheckResult",
    "GateError",
    "attempts_rate_drop_test",
    "attempts_rate_gate",
    "check_run",
    "load_baseline",
    "baseline_path",
    "sealed_run",
    "suite_digest",
    "track_counts",
    "track_tests",
    "write_baseline",
]

FORMAT = "simbench-baseline/2"
COUNT_KEYS: tuple[str, ...] = (
    "successes", "attempts", "episodes", "cleared", "placed", "objects", "sim_error_episodes",
)
"""The per-track counts of a baseline."""
TESTS_PER_TRACK = 4  # success rate, attempts per episode, completion, declutter
REGENERATE = "experiments/make_antipodal_ci.sh"


class GateError(ValueError):
    """The inputs cannot be compared (not a run, not a baseline, no common track)."""


@dataclass(frozen=True)
class CheckResult:
    failed: bool
    reason: str  # one line: the first failure (and how many more), or a summary of the passes
    lines: tuple[str, ...]  # one line per test of one track, "pass ..." or "FAIL ..."


def _load_run(run_dir: Path) -> tuple[Any, Any, dict[str, Any]]:
    run_dir = Path(run_dir)
    att, eps = run_dir / "attempts.parquet", run_dir / "episodes.parquet"
    if not att.is_file() or not eps.is_file():
        raise GateError(f"{run_dir} is not a run directory (no attempts.parquet / episodes.parquet)")
    manifest: dict[str, Any] = {}
    if (run_dir / "manifest.json").is_file():
        manifest = json.loads((run_dir / "manifest.json").read_text())
    return read_attempts(att), read_episodes(eps), manifest


def track_counts(attempts: Any, episodes: Any) -> dict[str, dict[str, int]]:
    """Per track the :data:`COUNT_KEYS` counts of a run's tables."""
    out: dict[str, dict[str, int]] = {}
    for track in dict.fromkeys(episodes["track"]):
        rows = counted_attempts(attempts[attempts["track"] == track])
        eps = episodes[episodes["track"] == track]
        # Files written before ``placed`` existed: one object per successful attempt.
        placed = eps["placed"] if "placed" in eps.columns else eps["successes"]
        out[str(track)] = {"successes": int(rows["success"].sum()), "attempts": len(rows),
                           "episodes": len(eps), "cleared": int(eps["cleared"].sum()),
                           "placed": int(placed.sum()), "objects": int(eps["n_objects"].sum()),
                           "sim_error_episodes": int((eps["end_reason"] == "sim_error").sum())}
    return out


def _run_info(manifest: dict[str, Any]) -> dict[str, Any]:
    return {"detector": manifest.get("detector"), "suite": manifest.get("suite", {}).get("name"),
            "suite_config_hash": suite_digest(manifest), "tracks": manifest.get("tracks"),
            "scenes": manifest.get("scenes"), "trials": manifest.get("trials"), "seed": manifest.get("seed"),
            "config_hash": manifest.get("config_hash"), "git_revision": manifest.get("git_revision")}


def _same_but_seed(manifest: dict[str, Any]) -> str:
    hashed = dict(manifest.get("config", {}).get("hashed", {}))
    hashed.pop("seed", None)
    return json.dumps(hashed, sort_keys=True, default=str)


def suite_digest(manifest: dict[str, Any]) -> str | None:
    """16-hex SHA-256 of a run's resolved suite configuration (None when the manifest lacks it):
    two runs with equal digests played the same world, objects, noise and protocol. The
    suite's free-text ``description`` is prose, not configuration, and is left out."""
    suite = manifest.get("config", {}).get("hashed", {}).get("suite")
    if suite is None:
        return None
    suite = {k: v for k, v in suite.items() if k != "description"}
    return hashlib.sha256(json.dumps(suite, sort_keys=True, default=str).encode()).hexdigest()[:16]


def write_baseline(run_dirs: Path | list[Path], out_file: Path) -> dict[str, Any]:
    """Write the baseline of one finished run, or of several pooled; returns it.

    Pooled runs must share their configuration except the seed: their counts add up, which
    makes the baseline's rates precise and the gate more powerful (the run it is compared with
    is then the only noisy side).
    """
    dirs = [Path(run_dirs)] if isinstance(run_dirs, (str, Path)) else [Path(d) for d in run_dirs]
    pooled: dict[str, dict[str, int]] = {}
    infos: list[tuple[Path, dict[str, Any]]] = []
    for d in dirs:
        att, eps, manifest = _load_run(d)
        failed = manifest.get("status", {}).get("episodes_failed", [])
        if failed or _incomplete(manifest, len(eps)):
            raise GateError(f"{d} has failed or missing episodes; a baseline needs complete runs")
        if infos and _same_but_seed(manifest) != _same_but_seed(infos[0][1]):
            raise GateError(f"{d} has another configuration than {dirs[0]} (only the seed may differ)")
        infos.append((d, manifest))
        if len(eps) == 0:
            raise GateError(f"{d} has no episodes; a baseline over nothing would gate nothing")
        for track, c in track_counts(att, eps).items():
            into = pooled.setdefault(track, dict.fromkeys(COUNT_KEYS, 0))
            for k, v in c.items():
                into[k] += v
    run = _run_info(infos[0][1])
    run["seed"] = [m.get("seed") for _, m in infos] if len(infos) > 1 else run["seed"]
    run["runs"] = len(infos)
    baseline = {"format": FORMAT, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "run": run,
                "tracks": pooled}
    out_file = Path(out_file)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(json.dumps(baseline, indent=2) + "\n")
    return baseline


def baseline_path(name_or_path: str | Path) -> Path:
    """A baseline file: a path, or the name of one shipped in the package (``antipodal-ci``)."""
    path = Path(name_or_path)
    if path.is_file() or path.suffix:
        return path
    packaged = package_path("baselines", f"{name_or_path}.json")
    return packaged if packaged.is_file() else path


def load_baseline(path: Path) -> dict[str, Any]:
    """Read a ``simbench-baseline/2`` file; a one-line :class:`GateError` for anything else."""
    path = baseline_path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise GateError(f"baseline {path} not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise GateError(f"baseline {path} is not readable JSON: {exc}") from None
    if isinstance(data, dict) and data.get("format") == "simbench-baseline/1":
        raise GateError(f"baseline {path} is format simbench-baseline/1 (success counts only); "
                        f"regenerate it with {REGENERATE}")
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("tracks"), dict):
        raise GateError(f"{path} is not a simbench baseline (format {FORMAT})")
    for track, counts in data["tracks"].items():
        lacking = [k for k in COUNT_KEYS if not isinstance(counts, dict) or k not in counts]
        if lacking:
            raise GateError(f"baseline {path} track {track} lacks {', '.join(lacking)}")
    return data


def _incomplete(manifest: dict[str, Any], episodes: int) -> str:
    status = manifest.get("status", {})
    failed = status.get("episodes_failed", [])
    total = status.get("episodes_total", manifest.get("episodes_total"))
    if failed:
        return f"run incomplete: {len(failed)} episode(s) failed (e.g. {' '.join(map(str, failed[0]))})"
    if total is not None and episodes < int(total):
        return f"run incomplete: {episodes} of {total} episodes"
    return ""


def attempts_rate_drop_test(a_run: int, e_run: int, a_base: int, e_base: int) -> float:
    """p-value that the run makes *fewer* counted attempts per episode than the baseline.

    Conditional test of two Poisson rates: with ``a ~ Poisson(λ e)`` on each side and equal λ,
    given the total ``T = a_run + a_base`` the run's count is ``Binomial(T, q)`` with
    ``q = e_run / (e_run + e_base)``; ``p = P(X <= a_run)``. Attempts per episode are
    bounded (at most ``max_attempts``), i.e. under-dispersed relative to Poisson, which
    makes the test conservative. Returns 1.0 when either side has no episodes or the
    baseline has no attempts (nothing to fall below).
    """
    for a, e in ((a_run, e_run), (a_base, e_base)):
        if a < 0 or e < 0:
            raise ValueError(f"need attempts and episodes >= 0, got {a} attempts in {e} episodes")
    if e_run == 0 or e_base == 0 or a_base == 0:
        return 1.0
    return float(binom.cdf(a_run, a_run + a_base, e_run / (e_run + e_base)))


def attempts_rate_gate(a_run: int, e_run: int, a_base: int, e_base: int, alpha: float = 0.05,
                       label: str = "counted attempts per episode") -> GateResult:
    """Apply :func:`attempts_rate_drop_test` at level ``alpha`` with a one-line reason."""
    p = attempts_rate_drop_test(a_run, e_run, a_base, e_base)
    r_run = a_run / e_run if e_run else float("nan")
    r_base = a_base / e_base if e_base else float("nan")
    verdict = "significantly below" if p < alpha else "not significantly below"
    reason = (f"{label} {r_run:.2f} ({a_run}/{e_run}) is {verdict} baseline {r_base:.2f} "
              f"({a_base}/{e_base}): one-sided conditional Poisson p = {p:.3g}, alpha = {alpha:g}")
    return GateResult(failed=p < alpha, p_value=p, reason=reason)


def _success_gate(k_run: int, n_run: int, k_base: int, n_base: int, alpha: float, label: str) -> GateResult:
    """:func:`drop_gate`, with a readable line for a run without counted attempts (p = 1 there:
    the attempts-per-episode test is the one that catches a detector that never tries)."""
    if n_run == 0:
        return GateResult(False, 1.0, f"{label}: no counted attempts (0/0), nothing to compare with baseline "
                                      f"{k_base}/{n_base}: p = 1, alpha = {alpha:g}")
    return drop_gate(k_run, n_run, k_base, n_base, alpha=alpha, label=label)


def track_tests(track: str, mine: dict[str, int], base: dict[str, Any], alpha: float) -> list[GateResult]:
    """The four tests of one track, in the order a failure is reported (cause before effect)."""
    b = {k: int(base[k]) for k in COUNT_KEYS}
    return [
        _success_gate(mine["successes"], mine["attempts"], b["successes"], b["attempts"], alpha=alpha,
                      label=f"{track} success rate"),
        attempts_rate_gate(mine["attempts"], mine["episodes"], b["attempts"], b["episodes"], alpha=alpha,
                           label=f"{track} counted attempts per episode"),
        drop_gate(mine["cleared"], mine["episodes"], b["cleared"], b["episodes"], alpha=alpha,
                  label=f"{track} completion"),
        # Objects of one episode share its scene and its attempts, so they are correlated and
        # Fisher's independence assumption is only approximate here; the A/A measurement
        # (results/baselines/README.md) is what vouches for this test's false-alarm rate.
        drop_gate(mine["placed"], mine["objects"], b["placed"], b["objects"], alpha=alpha,
                  label=f"{track} declutter"),
    ]


def _sim_errors(attempts: Any, episodes: Any, track: str) -> str:
    """A one-line description of the track's sim_errors ("" when there are none)."""
    eps = episodes[(episodes["track"] == track) & (episodes["end_reason"] == "sim_error")]
    rows = attempts[(attempts["track"] == track) & (attempts["outcome"] == "sim_error")]
    if eps.empty and rows.empty:
        return ""
    first = eps.iloc[0] if not eps.empty else rows.iloc[0]
    return (f"{track} physics diverged: {len(eps)} sim_error episode(s), {len(rows)} sim_error attempt(s) "
            f"(e.g. scene {int(first['scene'])} trial {int(first['trial'])})")


def sealed_run(manifest: dict[str, Any]) -> bool:
    """Whether every session of a run had its detector behind the protocol (``--sealed``,
    ``exec:``, ``remote:``): then it provably saw only the frames."""
    sessions = manifest.get("sessions") or []
    return bool(sessions) and all(s.get("sealed") for s in sessions)


def check_run(run_dir: Path, baseline_path: Path, alpha: float = 0.05, require_sealed: bool = False,
              allow_suite_change: bool = False) -> CheckResult:
    """The gate; ``failed`` on a significant drop of any test on any track, on any sim_error,
    or on an incomplete run, and with ``require_sealed`` on a run whose detector was not sealed.
    Each test runs at ``alpha / (4 m)``, m = the baseline's tracks. A run of another suite
    content than the baseline's is a :class:`GateError` unless ``allow_suite_change``: its
    numbers answer another question."""
    if not 0.0 < alpha < 1.0:
        raise GateError(f"alpha must be in (0, 1), got {alpha}")
    baseline = load_baseline(baseline_path)
    att, eps, manifest = _load_run(run_dir)
    theirs = baseline.get("run", {}).get("suite_config_hash")
    mine = suite_digest(manifest)
    if theirs and mine and theirs != mine and not allow_suite_change:
        raise GateError(f"the run's suite ({mine}) is not the baseline's ({theirs}): renew the baseline "
                        f"or pass --allow-suite-change")
    run = track_counts(att, eps)
    tracks = list(baseline["tracks"])
    missing = [t for t in tracks if t not in run]
    if missing:
        raise GateError(f"run has no episodes of baseline track(s) {', '.join(missing)}")
    per_test = alpha / (TESTS_PER_TRACK * len(tracks))
    lines: list[str] = []
    physics: list[str] = []
    ranked: list[tuple[int, int, str]] = []  # (test, track) order: the first reported failure is the likeliest cause
    for i, track in enumerate(tracks):
        diverged = _sim_errors(att, eps, track)
        lines.append(f"FAIL {diverged}" if diverged else f"pass {track} physics: no sim_error")
        if diverged:
            physics.append(diverged)
        for j, g in enumerate(track_tests(track, run[track], baseline["tracks"][track], per_test)):
            lines.append(("FAIL " if g.failed else "pass ") + g.reason)
            if g.failed:
                ranked.append((j, i, g.reason))
    # sim_errors on a track the baseline lacks still mean the physics of this run diverged.
    for track in (t for t in run if t not in baseline["tracks"]):
        diverged = _sim_errors(att, eps, track)
        if diverged:
            physics.append(diverged)
    incomplete = _incomplete(manifest, len(eps))
    if require_sealed:
        sealed = sealed_run(manifest)
        lines.append(("pass" if sealed else "FAIL") + " sealed: the detector ran behind the protocol in every session"
                     + ("" if sealed else " (it did not: run with --sealed, exec: or remote:)"))
        if not sealed:
            incomplete = incomplete or "the run is not sealed (--require-sealed)"
    failures = ([incomplete] if incomplete else []) + physics + [r for _, _, r in sorted(ranked)]
    if failures:
        reason = failures[0] + (f" (and {len(failures) - 1} more)" if len(failures) > 1 else "")
        return CheckResult(True, reason, tuple(lines))
    summary = "; ".join(f"{t} {run[t]['successes']}/{run[t]['attempts']} in {run[t]['episodes']} episodes vs "
                        f"{int(b['successes'])}/{int(b['attempts'])} in {int(b['episodes'])}"
                        for t, b in baseline["tracks"].items())
    return CheckResult(False, f"no sim_error, no significant drop in success rate, attempts per episode, "
                              f"completion or declutter at alpha {alpha:g} ({summary})", tuple(lines))


def config_note(run_dir: Path, baseline_path: Path) -> str:
    """A warning line when the run's suite differs from the baseline's ("" when it matches)."""
    baseline = load_baseline(baseline_path)
    _, _, manifest = _load_run(run_dir)
    mine, theirs = _run_info(manifest), baseline.get("run", {})
    diffs = [k for k in ("detector", "suite_config_hash") if theirs.get(k) is not None and mine.get(k) != theirs.get(k)]
    return f"note: run and baseline differ in {', '.join(diffs)}" if diffs else ""
