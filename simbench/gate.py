"""The CI regression gate: ``simbench baseline`` writes one, ``simbench check`` tests a run.

A baseline is a small JSON file: per track the successes and counted attempts of a run, or
of several runs of one configuration with different seeds pooled (the success-rate
denominator of :mod:`simbench.metrics`), plus the configuration it came from.
``check`` runs :func:`simbench.metrics.drop_gate` — a one-sided Fisher exact test of "the
run's success rate is lower than the baseline's" — per track at ``alpha / m`` for m tracks
(Bonferroni), so the chance that an unchanged detector fails the gate on any track stays at
most ``alpha``. It also fails a run that is incomplete (failed or missing episodes): a gate
that passes on half the evidence is no gate.

Fisher's test treats attempts as independent; attempts of one episode share a scene, so
the real false-alarm rate can differ from the nominal one. It is measured with A/A runs
(same detector, other seeds; see the issue report) rather than assumed.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from simbench.metrics import counted_attempts, drop_gate
from simbench.records import read_attempts, read_episodes

__all__ = ["CheckResult", "GateError", "check_run", "load_baseline", "track_counts", "write_baseline"]

FORMAT = "simbench-baseline/1"


class GateError(ValueError):
    """The inputs cannot be compared (not a run, not a baseline, no common track)."""


@dataclass(frozen=True)
class CheckResult:
    failed: bool
    reason: str  # one line: the failing track's reason, or a summary of the passes
    lines: tuple[str, ...]  # one line per track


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
    """Per track: successes, counted attempts, episodes, cleared episodes."""
    out: dict[str, dict[str, int]] = {}
    for track in dict.fromkeys(episodes["track"]):
        rows = counted_attempts(attempts[attempts["track"] == track])
        eps = episodes[episodes["track"] == track]
        out[str(track)] = {"successes": int(rows["success"].sum()), "attempts": len(rows),
                           "episodes": len(eps), "cleared": int(eps["cleared"].sum())}
    return out


def _run_info(manifest: dict[str, Any]) -> dict[str, Any]:
    config = manifest.get("config", {})
    hashed = config.get("hashed", {})
    return {"detector": manifest.get("detector"), "suite": manifest.get("suite", {}).get("name"),
            "suite_config_hash": _digest(hashed.get("suite")), "tracks": manifest.get("tracks"),
            "scenes": manifest.get("scenes"), "trials": manifest.get("trials"), "seed": manifest.get("seed"),
            "config_hash": manifest.get("config_hash"), "git_revision": manifest.get("git_revision")}


def _same_but_seed(manifest: dict[str, Any]) -> str:
    hashed = dict(manifest.get("config", {}).get("hashed", {}))
    hashed.pop("seed", None)
    return json.dumps(hashed, sort_keys=True, default=str)


def _digest(obj: Any) -> str | None:
    if obj is None:
        return None
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def write_baseline(run_dirs: Path | list[Path], out_file: Path) -> dict[str, Any]:
    """Write the baseline of one finished run, or of several pooled; returns it.

    Pooled runs must share their configuration except the seed: their counts add up, which
    makes the baseline's rate precise and the gate more powerful (the run it is compared with
    is then the only noisy side).
    """
    dirs = [Path(run_dirs)] if isinstance(run_dirs, (str, Path)) else [Path(d) for d in run_dirs]
    pooled: dict[str, dict[str, int]] = {}
    infos = []
    for d in dirs:
        att, eps, manifest = _load_run(d)
        failed = manifest.get("status", {}).get("episodes_failed", [])
        if failed or _incomplete(manifest, len(eps)):
            raise GateError(f"{d} has failed or missing episodes; a baseline needs complete runs")
        if infos and _same_but_seed(manifest) != _same_but_seed(infos[0][1]):
            raise GateError(f"{d} has another configuration than {dirs[0]} (only the seed may differ)")
        infos.append((d, manifest))
        for track, c in track_counts(att, eps).items():
            into = pooled.setdefault(track, dict.fromkeys(c, 0))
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


def load_baseline(path: Path) -> dict[str, Any]:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise GateError(f"baseline {path} not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise GateError(f"baseline {path} is not readable JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("tracks"), dict):
        raise GateError(f"{path} is not a simbench baseline (format {FORMAT})")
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


def check_run(run_dir: Path, baseline_path: Path, alpha: float = 0.05) -> CheckResult:
    """The gate; ``failed`` on a significant drop on any track or an incomplete run."""
    if not 0.0 < alpha < 1.0:
        raise GateError(f"alpha must be in (0, 1), got {alpha}")
    baseline = load_baseline(baseline_path)
    att, eps, manifest = _load_run(run_dir)
    run = track_counts(att, eps)
    missing = [t for t in baseline["tracks"] if t not in run]
    if missing:
        raise GateError(f"run has no episodes of baseline track(s) {', '.join(missing)}")
    per_track = alpha / len(baseline["tracks"])
    lines, failures = [], []
    for track, base in baseline["tracks"].items():
        mine = run[track]
        g = drop_gate(mine["successes"], mine["attempts"], int(base["successes"]), int(base["attempts"]),
                      alpha=per_track, label=f"{track} success rate")
        lines.append(("FAIL " if g.failed else "pass ") + g.reason)
        if g.failed:
            failures.append(g.reason)
    incomplete = _incomplete(manifest, len(eps))
    if incomplete:
        failures.insert(0, incomplete)
    if failures:
        reason = failures[0] + (f" (and {len(failures) - 1} more)" if len(failures) > 1 else "")
        return CheckResult(True, reason, tuple(lines))
    summary = "; ".join(f"{t} {run[t]['successes']}/{run[t]['attempts']} vs {int(b['successes'])}/"
                        f"{int(b['attempts'])}" for t, b in baseline["tracks"].items())
    return CheckResult(False, f"no significant drop at alpha {alpha:g} ({summary})", tuple(lines))


def config_note(run_dir: Path, baseline_path: Path) -> str:
    """A warning line when the run's suite differs from the baseline's ("" when it matches)."""
    baseline = load_baseline(baseline_path)
    _, _, manifest = _load_run(run_dir)
    mine, theirs = _run_info(manifest), baseline.get("run", {})
    diffs = [k for k in ("detector", "suite_config_hash") if theirs.get(k) is not None and mine.get(k) != theirs.get(k)]
    return f"note: run and baseline differ in {', '.join(diffs)}" if diffs else ""
