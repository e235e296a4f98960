"""``--video``: one MP4 per episode, wrist view and an outside view side by side.

Frames are captured from the runner side without changes to the episode loop: the
executor's per-control-period ``_physics`` method is wrapped on the instance (every
``every``-th period renders both views), and :func:`simbench.harness.detector_call.recording` tells
where each attempt begins (every attempt calls the detector exactly once, in the episode's
thread, so the GL context is current there). The outcome of an attempt is only known when
the episode ends, so frames are kept JPEG-compressed (~20 kB each) and the overlay is drawn
while encoding. Rendering is read-only on ``MjData``: the tables are identical with and
without ``--video``.

Views are 320×240 without shadows or reflections (~5-10 ms each on a CPU; with shadows a
view costs ~60 ms). At ``every = 5`` (10 frames per simulated second) played at 20 fps the
video runs at 2× speed. Encoding uses H.264 through ``imageio-ffmpeg``, or OpenCV's MPEG-4
writer when that is not installed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import mujoco
import numpy as np

from simbench.api.records import AttemptRecord, EpisodeRecord
from simbench.files import atomic_path
from simbench.world import robot

__all__ = ["EpisodeVideo", "VideoOptions", "video_path"]

_GOOD = (40, 180, 60)
_BAD = (220, 50, 40)
_GREY = (200, 200, 200)


@dataclass(frozen=True)
class VideoOptions:
    every: int = 5  # control periods (20 ms) between frames
    fps: int = 20
    width: int = 320  # per view
    height: int = 240


def video_path(video_dir: Path, track: str, scene: int, trial: int) -> Path:
    return Path(video_dir) / f"{track}-scene{scene:02d}-trial{trial:02d}.mp4"


@dataclass
class _Frame:
    attempt: int  # attempt the frame belongs to (0 before the first detect call returns)
    jpeg: bytes


@dataclass
class EpisodeVideo:
    """Records one episode of a :class:`~simbench.harness.episode.SceneRuntime` (``attach`` … ``finish``)."""

    rt: Any  # SceneRuntime (typed loosely: this module must not import the episode loop)
    path: Path
    options: VideoOptions = field(default_factory=VideoOptions)
    only_attempt: int | None = None  # keep the frames of this attempt alone (``simbench replay --attempt``)

    def __post_init__(self) -> None:
        o, model = self.options, self.rt.scene.model
        self._renderer = mujoco.Renderer(model, o.height, o.width)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self._renderer.scene.flags[flag] = False
        self._outside = mujoco.MjvCamera()
        self._outside.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._outside.lookat[:] = [0.45, 0.15, 0.05]  # same framing as `simbench scene`'s overview
        self._outside.distance, self._outside.azimuth, self._outside.elevation = 1.5, 200.0, -35.0
        self._frames: list[_Frame] = []
        self._attempt = 0
        self._periods = 0

    # -- capture ----------------------------------------------------------------------------
    def attach(self) -> None:
        """Start capturing: wrap the executor's physics step (instance attribute, undone by finish)."""
        executor = self.rt.executor
        original = executor._physics

        def physics(data: mujoco.MjData, q_from: Any = None, q_to: Any = None) -> None:
            original(data, q_from, q_to)
            self._periods += 1
            if self._periods % self.options.every == 0:
                self.capture(data)

        executor._physics = physics

    def on_detect(self, _call: object) -> None:
        """A detector call returned: the frames that follow belong to the next attempt."""
        self._attempt += 1
        self.capture(self.rt.data)

    def capture(self, data: mujoco.MjData) -> None:
        views = []
        for camera in (robot.WRIST_CAMERA, self._outside):
            self._renderer.update_scene(data, camera=camera)
            views.append(self._renderer.render())
        rgb = np.concatenate(views, axis=1)
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
        if ok:
            self._frames.append(_Frame(self._attempt, jpeg.tobytes()))

    # -- output -----------------------------------------------------------------------------
    def discard(self) -> None:
        """Detach and free the renderer without writing anything."""
        self.rt.executor.__dict__.pop("_physics", None)
        self._renderer.close()
        self._frames = []

    def finish(self, episode: EpisodeRecord | None, attempts: list[AttemptRecord]) -> Path | None:
        """Overlay the outcomes, encode the MP4 (atomically), and detach; None when no frames."""
        self.capture(self.rt.data)  # the final state
        frames = [f for f in self._frames if self.only_attempt is None or f.attempt == self.only_attempt]
        self.discard()
        if not frames:
            return None
        outcomes = {a.attempt: a.outcome for a in attempts}
        o = self.options
        size = (2 * o.width, o.height)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.path, suffix=".mp4") as tmp:
            writer = _Writer(tmp, size, o.fps)
            try:
                for f in frames:
                    bgr = cv2.imdecode(np.frombuffer(f.jpeg, np.uint8), cv2.IMREAD_COLOR)
                    writer.write(_overlay(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), f.attempt, outcomes, episode))
            finally:
                writer.close()
        return self.path


def _overlay(rgb: np.ndarray, attempt: int, outcomes: dict[int, str], episode: EpisodeRecord | None) -> np.ndarray:
    img = np.ascontiguousarray(rgb)
    font = cv2.FONT_HERSHEY_SIMPLEX
    if episode is not None:
        title = f"{episode.track} scene {episode.scene} trial {episode.trial}"
        cv2.putText(img, title, (8, 18), font, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    if attempt in outcomes:
        outcome = outcomes[attempt]
        colour = _GOOD if outcome == "success" else _BAD
        cv2.putText(img, f"attempt {attempt}: {outcome}", (8, 40), font, 0.6, colour, 2, cv2.LINE_AA)
    # The tally so far: one coloured box per finished attempt.
    x = 8
    for a in sorted(k for k in outcomes if k <= attempt):
        colour = _GOOD if outcomes[a] == "success" else (_GREY if outcomes[a] == "no_grasp" else _BAD)
        cv2.rectangle(img, (x, img.shape[0] - 18), (x + 12, img.shape[0] - 6), colour, -1)
        x += 16
    return img


class _Writer:
    """H.264 via imageio-ffmpeg when installed, else OpenCV's mp4v."""

    def __init__(self, path: Path, size: tuple[int, int], fps: int) -> None:
        self._gen: Any = None
        self._cv: Any = None
        try:
            import imageio_ffmpeg

            self._gen = imageio_ffmpeg.write_frames(str(path), size, fps=fps, codec="libx264", quality=7,
                                                    pix_fmt_in="rgb24", macro_block_size=8,
                                                    ffmpeg_log_level="error")
            self._gen.send(None)
        except ImportError:
            self._cv = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)

    def write(self, rgb: np.ndarray) -> None:
        if self._gen is not None:
            self._gen.send(np.ascontiguousarray(rgb).tobytes())
        else:
            self._cv.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        if self._gen is not None:
            self._gen.close()
        elif self._cv is not None:
            self._cv.release()
