"""``simbench bench attempt``: where real attempts spend their time, phase by phase.

Plays real episodes of a suite (one process, the run's own code path: the same seeds, noise,
detector call and executor as ``simbench run``) and reports, per executor phase (plan,
translate, rotate, advance, close, lift, return, to_bin, release, retreat, home):

- how often it ran, its simulated seconds, the physics and IK wall time it cost;
- the mean number of MuJoCo contacts per control period (what the solver had to resolve);

and per attempt the render and detector wall time, so the parts add up to the run's cost.
Wall times are of this shared machine; compare variants side by side in one invocation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from simbench.api.records import is_counted
from simbench.control.timings import PhaseTiming
from simbench.world.suite import load_suite

__all__ = ["AttemptProfile", "bench_attempt", "profile_attempts"]


@dataclass
class AttemptProfile:
    """Totals over the profiled episodes."""

    episodes: int = 0
    attempts: int = 0  # counted attempts (the robot moved)
    render_s: float = 0.0
    detect_s: float = 0.0
    exec_s: float = 0.0
    wall_s: float = 0.0
    phases: dict[str, PhaseTiming] | None = None


def profile_attempts(suite_name: str, detector: str, tracks: tuple[str, ...] | None = None, scenes: int = 2,
                     trials: int = 1, seed: int = 0) -> AttemptProfile:
    """Play ``trials`` episodes of the first ``scenes`` scenes of each track and profile them."""
    from simbench.api.registry import get_detector
    from simbench.harness.episode import SceneRuntime, run_episode

    suite = load_suite(suite_name)
    det = get_detector(detector)
    prof = AttemptProfile(phases={})
    assert prof.phases is not None
    t_all = time.perf_counter()
    for track in tracks or tuple(suite.tracks):
        for scene in range(1, scenes + 1):
            rt = SceneRuntime.build(suite, track, scene)
            try:
                for trial in range(trials):
                    rt.executor.timings.phases.clear()
                    _, attempts = run_episode(rt, det, trial, seed)
                    prof.episodes += 1
                    for a in attempts:
                        prof.attempts += int(is_counted(a.outcome))
                        prof.render_s += a.render_s
                        prof.detect_s += a.detect_s
                        prof.exec_s += a.exec_s
                    for name, ph in rt.executor.timings.phases.items():
                        prof.phases.setdefault(name, PhaseTiming()).add(ph)
            finally:
                rt.close()
    prof.wall_s = time.perf_counter() - t_all
    return prof


PHASE_ORDER = ("plan", "translate", "rotate", "advance", "close", "lift", "return", "to_bin", "release",
               "retreat", "home")


def bench_attempt(suite_name: str, detector: str, tracks: tuple[str, ...] | None = None, scenes: int = 2,
                  trials: int = 1, seed: int = 0) -> str:
    """The profile of :func:`profile_attempts` as a table (per counted attempt)."""
    p = profile_attempts(suite_name, detector, tracks, scenes, trials, seed)
    assert p.phases is not None
    n = max(p.attempts, 1)
    lines = [f"simbench bench attempt — suite {suite_name}, detector {detector}, {p.episodes} episodes, "
             f"{p.attempts} counted attempts, {p.wall_s:.1f} s wall (one process)",
             "per counted attempt:",
             f"  {'phase':<10} {'runs':>6} {'sim s':>8} {'physics s':>10} {'IK s':>8} {'contacts':>9} "
             f"{'real-time':>10}"]
    names = [k for k in PHASE_ORDER if k in p.phases] + sorted(set(p.phases) - set(PHASE_ORDER))
    tot = PhaseTiming()
    for name in names:
        ph = p.phases[name]
        tot.add(ph)
        lines.append(f"  {name:<10} {ph.count / n:6.2f} {ph.sim_s / n:8.3f} {ph.physics_s / n:10.3f} "
                     f"{ph.ik_s / n:8.3f} {ph.mean_contacts:9.1f} {ph.realtime:9.1f}x")
    lines.append(f"  {'total':<10} {'':>6} {tot.sim_s / n:8.3f} {tot.physics_s / n:10.3f} {tot.ik_s / n:8.3f} "
                 f"{tot.mean_contacts:9.1f} {tot.realtime:9.1f}x")
    other = p.exec_s - tot.physics_s - tot.ik_s
    lines += [f"  render (observe)   {p.render_s / n:8.3f} s",
              f"  detect             {p.detect_s / n:8.3f} s",
              f"  execute            {p.exec_s / n:8.3f} s  (physics + IK above, {other / n:.3f} s other)",
              f"  wall per attempt   {p.wall_s / n:8.3f} s  (scene builds and settles included)"]
    return "\n".join(lines)
