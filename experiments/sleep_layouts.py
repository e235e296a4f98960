"""Do sleeping objects settle into other layouts? Layout statistics with sleeping off and on.

For scenes 1-7 × trials 0-5 of a table4 track: drop and settle the objects (the trial's own
seeds) with sleeping off, then on, and report the share of objects upright (tilt < 10°) and
lying (> 80°), the mean tilt, the simulated settle time, and how far objects still move in
the 1 s of physics after the settle (median and worst over layouts): soft contacts let
objects at rest creep, and sleeping stops that.

    python experiments/sleep_layouts.py [TRACK]        (default transparent)
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

from simbench.world.scene import build_scene
from simbench.world.suite import load_suite
from simbench.world.trial import start_trial

SLEEP = int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def main() -> None:
    track = sys.argv[1] if len(sys.argv) > 1 else "transparent"
    suite = load_suite("table4")
    for sleep in (False, True):
        tilts, sims, drifts = [], [], []
        for scene in range(1, 8):
            sm = build_scene(suite, track, scene)
            m = sm.model
            m.opt.enableflags = (m.opt.enableflags | SLEEP) if sleep else (m.opt.enableflags & ~SLEEP)
            d = mujoco.MjData(m)
            for trial in range(6):
                r, _ = start_trial(sm, d, suite, trial, 0)
                sims.append(r.sim_time)
                ids = sm.info.body_ids
                tilts += list(np.degrees(np.arccos(np.clip(d.xmat[ids].reshape(-1, 3, 3)[:, 2, 2], -1, 1))))
                before = d.xpos[ids].copy()
                mujoco.mj_step(m, d, nstep=int(round(1.0 / m.opt.timestep)))
                drifts.append(float(np.linalg.norm(d.xpos[ids] - before, axis=1).max()))
        t = np.array(tilts)
        print(f"{track} sleep {'on ' if sleep else 'off'}: {len(t)} objects, upright {np.mean(t < 10):.3f}, "
              f"lying {np.mean(t > 80):.3f}, mean tilt {t.mean():.1f} deg, settle {np.mean(sims):.2f} s simulated, "
              f"largest move in the next 1 s: median {np.median(drifts) * 1e3:.2f} mm, worst {max(drifts) * 1e3:.1f} mm")


if __name__ == "__main__":
    main()
