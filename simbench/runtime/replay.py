"""``simbench replay``: play one recorded episode again from its seeds, and check it.

Every episode is a pure function of (suite, detector, track, scene, trial, seed): the run's
manifest records all of them (:func:`simbench.runtime.run.config_from_manifest`), so the
episode can be re-simulated in this process, with the detector built from the recorded spec
(behind the protocol again when the run was sealed), optionally filmed with the ``--video``
recorder (:class:`simbench.harness.video.EpisodeVideo`, wrist | outside view with the
outcome overlays). The replay's attempts are compared with the recorded ones on what the
judge decided (attempt number, outcome, object); :attr:`Replay.identical` says whether they
all agree, and :attr:`Replay.differences` lists the ones that do not. The episode is the same
pure function of its seeds only on the same kind of CPU (:mod:`simbench.runtime.machine`):
:attr:`Replay.machine` says when the run was recorded on another.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from simbench.api.records import AttemptRecord
from simbench.evaluation.gate import sealed_run
from simbench.evaluation.tables import read_attempts
from simbench.runtime.machine import float_difference
from simbench.runtime.probe import worker_detector
from simbench.runtime.run import config_from_manifest, load_manifest

__all__ = ["Replay", "ReplayError", "replay_episode"]


class ReplayError(ValueError):
    """The episode cannot be replayed (not a run, not one of its episodes); one line."""


@dataclass(frozen=True)
class Replay:
    recorded: tuple[tuple[int, str, str], ...]  # (attempt, outcome, object) as stored
    replayed: tuple[tuple[int, str, str], ...]
    video: Path | None
    machine: str = ""  # why the recording machine may compute other floats ("" when nothing says so)

    @property
    def identical(self) -> bool:
        return self.recorded == self.replayed

    @property
    def differences(self) -> list[str]:
        rec, rep = dict((a, (o, x)) for a, o, x in self.recorded), dict((a, (o, x)) for a, o, x in self.replayed)
        out = []
        for a in sorted(set(rec) | set(rep)):
            if rec.get(a) != rep.get(a):
                fmt = lambda v: "nothing" if v is None else f"{v[0]}" + (f" ({v[1]})" if v[1] else "")  # noqa: E731
                out.append(f"attempt {a}: recorded {fmt(rec.get(a))}, replayed {fmt(rep.get(a))}")
        return out


def _key(a: AttemptRecord) -> tuple[int, str, str]:
    return int(a.attempt), str(a.outcome), str(a.object)


def replay_episode(run_dir: Path, track: str, scene: int, trial: int, video: Path | None = None,
                   attempt: int | None = None) -> Replay:
    """Re-simulate episode (track, scene, trial) of ``run_dir``; film it to ``video`` (only
    attempt ``attempt`` when given) and return what was recorded and what happened."""
    from simbench.api.registry import get_detector
    from simbench.harness.detector_call import recording
    from simbench.harness.episode import SceneRuntime, run_episode
    from simbench.harness.video import EpisodeVideo

    run_dir = Path(run_dir)
    manifest = load_manifest(run_dir)
    if manifest is None or not (run_dir / "attempts.parquet").is_file():
        raise ReplayError(f"{run_dir} is not a run directory (no manifest.json / attempts.parquet)")
    cfg = config_from_manifest(manifest)
    if track not in cfg.tracks or not 1 <= scene <= cfg.scenes or not 0 <= trial < cfg.trials:
        raise ReplayError(f"{run_dir} has no episode {track} scene {scene} trial {trial} "
                          f"(tracks {', '.join(cfg.tracks)}; scenes 1-{cfg.scenes}; trials 0-{cfg.trials - 1})")
    att = read_attempts(run_dir / "attempts.parquet")
    mine = att[(att["track"] == track) & (att["scene"] == scene) & (att["trial"] == trial)].sort_values("attempt")
    if mine.empty:
        raise ReplayError(f"{run_dir} has not recorded {track} scene {scene} trial {trial} (an unfinished run?)")
    if attempt is not None and attempt not in set(mine["attempt"]):
        raise ReplayError(f"episode {track} scene {scene} trial {trial} has attempts 1-{int(mine['attempt'].max())}")
    recorded = tuple((int(r.attempt), str(r.outcome), str(r.object)) for r in mine.itertuples())
    detector = get_detector(worker_detector(cfg.detector, sealed_run(manifest)))
    rt = SceneRuntime.build(cfg.suite, track, scene)
    try:
        film = EpisodeVideo(rt, Path(video), only_attempt=attempt) if video is not None else None
        if film:
            film.attach()
        with recording(film.on_detect if film else None):
            episode, attempts = run_episode(rt, detector, trial, cfg.seed, detect_timeout=cfg.detect_timeout)
        written = film.finish(episode, attempts) if film else None
    finally:
        rt.close()
        close = getattr(detector, "close", None)
        if callable(close):
            close()
    return Replay(recorded, tuple(_key(a) for a in attempts), written, float_difference(manifest.get("machine")))
