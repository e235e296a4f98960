"""``simbench view``: watch one episode in MuJoCo's interactive viewer, or record it.

The episode is the one ``simbench run`` plays for (suite, track, scene, trial, seed) with that
detector. :func:`view_episode` opens ``mujoco.viewer.launch_passive`` on the scene's model and
data and syncs it after every control period, at real time (50 Hz), then keeps the window
until it is closed. It needs a display: without ``DISPLAY`` / ``WAYLAND_DISPLAY`` it raises
:class:`NoDisplay` with the way out, :func:`record_episode`, which writes the same episode
as an MP4 with the ``--video`` recorder (:class:`simbench.harness.video.EpisodeVideo`).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from simbench.api.registry import get_detector
from simbench.harness.detector_call import recording
from simbench.harness.episode import SceneRuntime, run_episode
from simbench.harness.video import EpisodeVideo
from simbench.world.suite import load_suite

__all__ = ["NoDisplay", "record_episode", "view_episode"]


class NoDisplay(RuntimeError):
    """There is no display to open the viewer on (one line, with the alternative)."""


def record_episode(suite: str, track: str, scene: int, trial: int, seed: int, detector: str, path: Path) -> Path:
    """Play the episode and write it to ``path`` (wrist | outside view, outcome overlays)."""
    rt = SceneRuntime.build(load_suite(suite), track, scene)
    try:
        film = EpisodeVideo(rt, Path(path))
        film.attach()
        with recording(film.on_detect):
            episode, attempts = run_episode(rt, get_detector(detector), trial, seed)
        written = film.finish(episode, attempts)
    finally:
        rt.close()
    assert written is not None
    return written


def view_episode(suite: str, track: str, scene: int, trial: int, seed: int, detector: str,
                 hold: bool = True) -> None:
    """Play the episode in the passive viewer at real time; with ``hold``, until the window closes."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise NoDisplay("no display to open the viewer on (DISPLAY is unset); "
                        "`simbench view ... --record episode.mp4` writes the episode as a video instead")
    import mujoco.viewer

    rt = SceneRuntime.build(load_suite(suite), track, scene)
    det = get_detector(detector)
    executor = rt.executor
    original = executor._physics
    period = executor.config.control_dt
    try:
        with mujoco.viewer.launch_passive(rt.scene.model, rt.data) as viewer:
            clock = [time.perf_counter()]

            def physics(data: Any, q_from: Any = None, q_to: Any = None) -> None:
                original(data, q_from, q_to)
                viewer.sync()
                clock[0] += period
                time.sleep(max(0.0, clock[0] - time.perf_counter()))

            executor._physics = physics  # instance attribute: the class method stays untouched
            run_episode(rt, det, trial, seed)
            executor.__dict__.pop("_physics", None)
            while hold and viewer.is_running():
                viewer.sync()
                time.sleep(0.05)
    finally:
        executor.__dict__.pop("_physics", None)
        rt.close()
