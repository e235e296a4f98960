"""One trial of a scene: seeded layout, robot at its observation pose, ready to sense.

Seeds (docs/evaluation.md): the object set comes from (suite, track, scene); a trial's layout
and its sensor noise come from (suite, track, scene, trial, seed), through independent streams
so that changing the noise model never changes the layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from simbench.world.layout import LayoutResult, settle
from simbench.world.scene import SceneModel
from simbench.world.suite import Suite, stable_seed


@dataclass(frozen=True)
class TrialSeeds:
    layout: np.random.SeedSequence
    noise: np.random.SeedSequence
    detector: int  # passed to Detector.reset


def trial_seeds(suite: Suite, track: str, scene: int, trial: int, seed: int) -> TrialSeeds:
    root = stable_seed(suite.name, track, scene, trial, seed)
    layout, noise, det = root.spawn(3)
    return TrialSeeds(layout=layout, noise=noise, detector=int(det.generate_state(1)[0]))


def start_trial(scene: SceneModel, data: mujoco.MjData, suite: Suite, trial: int,
                seed: int) -> tuple[LayoutResult, TrialSeeds]:
    """Reset ``data`` to a freshly settled layout of the trial; return the seeds used."""
    seeds = trial_seeds(suite, scene.info.track, scene.info.scene, trial, seed)
    result = settle(scene, data, suite.workspace, np.random.default_rng(seeds.layout))
    return result, seeds
