"""Does island sleeping change how a grasp executes? The same layout and grasp, sleep off and on.

For each (scene, trial) of a table4 track: lay the objects out and settle them with sleeping
off (the layouts every run had before sleeping), render the first frame exactly as an
episode does (same seeds and noise), let the detector choose, and execute that one grasp
twice from the same saved state: once with sleeping off, once on. The two executions differ
in nothing but the flag, so any change of outcome is sleeping's effect on the execution
itself, apart from its effect on the layouts.

    python experiments/sleep_fidelity.py [TRACK] [TRIALS] [DETECTOR]   (default transparent 10 antipodal)

Prints the outcome pairs that differ and the table of (off, on) outcome counts. With
``--every-attempt`` it plays whole episodes as a run does (sleeping on) and executes every
attempt's grasp a second time, from the same saved state, with sleeping off: the table is
then split into first and later attempts.
"""

from __future__ import annotations

import collections
import sys
from typing import Any

import mujoco
import numpy as np

from simbench.api.registry import get_detector
from simbench.harness.episode import SceneRuntime, _positions, _State, observe, run_episode, select_grasp
from simbench.harness.judge import in_bin, judge_attempt
from simbench.world.suite import load_suite
from simbench.world.trial import start_trial

SLEEP = int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def _execute(rt: SceneRuntime, snapshot: mujoco.MjData, sleep: bool, tcp: np.ndarray, width: float) -> str:
    model, data, suite = rt.scene.model, rt.data, rt.suite
    mujoco.mj_copyData(data, model, snapshot)
    model.opt.enableflags = (model.opt.enableflags | SLEEP) if sleep else (model.opt.enableflags & ~SLEEP)
    was = in_bin(_positions(rt), suite.bin, rt.scene.info.table_height)
    result = rt.executor.execute(data, tcp, width)
    now = in_bin(_positions(rt), suite.bin, rt.scene.info.table_height)
    return str(judge_attempt(result, was, now).outcome)


def every_attempt(track: str, trials: int, detector: Any) -> None:
    """Whole episodes with sleeping on; each attempt also executed with sleeping off."""
    suite = load_suite("table4")
    pairs: dict[str, collections.Counter[tuple[str, str]]] = {"first": collections.Counter(),
                                                              "later": collections.Counter()}
    for scene in range(1, len(suite.tracks[track].objects) + 1):
        rt = SceneRuntime.build(suite, track, scene)
        execute, count = rt.executor.execute, [0]

        def both(data: mujoco.MjData, tcp: np.ndarray, width: float) -> Any:
            count[0] += 1
            snapshot = mujoco.MjData(rt.scene.model)
            mujoco.mj_copyData(snapshot, rt.scene.model, data)
            rt.executor.execute = execute
            try:
                off = _execute(rt, snapshot, False, tcp, width)
                mujoco.mj_copyData(data, rt.scene.model, snapshot)
                rt.scene.model.opt.enableflags |= SLEEP
                was = in_bin(_positions(rt), rt.suite.bin, rt.scene.info.table_height)
                result = execute(data, tcp, width)
                now = in_bin(_positions(rt), rt.suite.bin, rt.scene.info.table_height)
                on = str(judge_attempt(result, was, now).outcome)
            finally:
                rt.executor.execute = both
            pairs["first" if count[0] == 1 else "later"][(off, on)] += 1
            return result

        rt.executor.execute = both
        try:
            for trial in range(trials):
                count[0] = 0
                rt.scene.model.opt.enableflags |= SLEEP
                run_episode(rt, detector, trial, 0)
        finally:
            rt.close()
    for which, table in pairs.items():
        n = sum(table.values())
        same = sum(c for (a, b), c in table.items() if a == b)
        print(f"{track}, {which} attempts: {n} executed twice; same outcome {same}/{n}")
        for (a, b), c in sorted(table.items(), key=lambda kv: -kv[1]):
            print(f"  off {a:<10} on {b:<10} {c}")


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--every-attempt"]
    track = args[0] if args else "transparent"
    trials = int(args[1]) if len(args) > 1 else 10
    detector = get_detector(args[2] if len(args) > 2 else "antipodal")
    if "--every-attempt" in sys.argv:
        every_attempt(track, trials, detector)
        return
    suite = load_suite("table4")
    pairs: collections.Counter[tuple[str, str]] = collections.Counter()
    for scene in range(1, len(suite.tracks[track].objects) + 1):
        rt = SceneRuntime.build(suite, track, scene)
        model = rt.scene.model
        try:
            for trial in range(trials):
                model.opt.enableflags &= ~SLEEP  # the layout as before sleeping
                _, seeds = start_trial(rt.scene, rt.data, suite, trial, 0)
                detector.reset(seeds.detector)
                state = _State(active=np.ones(len(rt.scene.info.objects), dtype=bool))
                obs, _ = observe(rt, np.random.default_rng(seeds.noise), state, privileged=False)
                grasps = detector.detect(obs)
                chosen = select_grasp(rt, grasps, obs.world_T_cam) if len(grasps) else None
                if chosen is None:
                    continue
                row, tcp, _ = chosen
                snapshot = mujoco.MjData(model)
                mujoco.mj_copyData(snapshot, model, rt.data)
                off = _execute(rt, snapshot, False, tcp, float(grasps.widths[row]))
                on = _execute(rt, snapshot, True, tcp, float(grasps.widths[row]))
                pairs[(off, on)] += 1
                if off != on:
                    print(f"{track} scene {scene} trial {trial}: sleep off {off}, on {on}", flush=True)
        finally:
            rt.close()
    n = sum(pairs.values())
    same = sum(c for (a, b), c in pairs.items() if a == b)
    print(f"{track}: {n} first attempts executed twice; same outcome {same}/{n}")
    for (a, b), c in sorted(pairs.items(), key=lambda kv: -kv[1]):
        print(f"  off {a:<10} on {b:<10} {c}")


if __name__ == "__main__":
    main()
