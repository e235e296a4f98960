"""Physics settings side by side on real table4 attempts: speed and outcomes.

Plays the first scenes of each table4 track with a detector, one process, with the scene
models changed after they are built:

    python experiments/physics_levers.py VARIANT [SCENES] [DETECTOR]

VARIANT joins settings with '+': ``base`` (the shipped model), ``nosleep`` (island sleeping
off), ``dt0.004`` (timestep), ``it50`` (solver iterations), ``tol1e-6`` (solver tolerance).
Run the variants one after another in one shell and compare the lines (physics wall time and
contacts per control period per counted attempt, the outcome counts); this machine is shared,
so alternate them (``base nosleep base nosleep``) rather than trust one pair.
"""

from __future__ import annotations

import collections
import sys

import mujoco

import simbench.harness.episode as episode
from simbench.bench.attempt import profile_attempts


def _apply(model: mujoco.MjModel, variant: str) -> None:
    for v in variant.split("+"):
        if v == "nosleep":
            model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        elif v.startswith("dt"):
            model.opt.timestep = float(v[2:])
        elif v.startswith("it"):
            model.opt.iterations = int(v[2:])
        elif v.startswith("tol"):
            model.opt.tolerance = float(v[3:])
        elif v != "base":
            sys.exit(f"unknown variant {v!r}")


def main() -> None:
    variant = sys.argv[1]
    scenes = int(sys.argv[2]) if len(sys.argv) > 2 else 2
    detector = sys.argv[3] if len(sys.argv) > 3 else "antipodal"
    build, play = episode.build_scene, episode.run_episode
    outcomes: collections.Counter[str] = collections.Counter()

    def build_changed(*args, **kwargs):  # type: ignore[no-untyped-def]
        sm = build(*args, **kwargs)
        _apply(sm.model, variant)
        return sm

    def play_counted(*args, **kwargs):  # type: ignore[no-untyped-def]
        ep, records = play(*args, **kwargs)
        outcomes.update(r.outcome for r in records)
        return ep, records

    episode.build_scene, episode.run_episode = build_changed, play_counted
    p = profile_attempts("table4", detector, None, scenes, 1, 0)
    assert p.phases is not None
    n = max(p.attempts, 1)
    physics = sum(ph.physics_s for ph in p.phases.values())
    sim = sum(ph.sim_s for ph in p.phases.values())
    contacts = sum(ph.contacts for ph in p.phases.values()) / max(1, sum(ph.periods for ph in p.phases.values()))
    print(f"{variant:16s} attempts {p.attempts:3d}  wall {p.wall_s / n:.3f} s  physics {physics / n:.3f} s  "
          f"sim {sim / n:.2f} s ({sim / max(physics, 1e-9):.0f}x real time)  contacts {contacts:.1f}  "
          f"render {p.render_s / n:.3f} s  detect {p.detect_s / n:.3f} s  {dict(sorted(outcomes.items()))}")


if __name__ == "__main__":
    main()
