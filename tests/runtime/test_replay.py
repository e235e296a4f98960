"""`simbench replay`: a recorded episode plays again from its seeds to the same outcomes, and says so;
a record that does not match is reported; `--video failures` keeps only failed episodes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from runner_helpers import reference_run, run, tiny_config, write_suite

from simbench.cli import main
from simbench.runtime.replay import ReplayError, replay_episode


def _episodes(run_dir: Path) -> pd.DataFrame:
    return pd.read_parquet(run_dir / "attempts.parquet")


def test_every_recorded_episode_replays_to_its_outcomes(capsys: pytest.CaptureFixture[str]) -> None:
    ref = reference_run()
    att = _episodes(ref)
    keys = att[["track", "scene", "trial"]].drop_duplicates().itertuples(index=False)
    for track, scene, trial in keys:
        r = replay_episode(ref, track, int(scene), int(trial))
        assert r.identical and len(r.replayed) == int(((att.track == track) & (att.scene == scene)
                                                        & (att.trial == trial)).sum())
    track, scene, trial = att.iloc[0][["track", "scene", "trial"]]
    assert main(["replay", str(ref), "--track", track, "--scene", str(scene), "--trial", str(trial)]) == 0
    assert "identical to the recorded ones" in capsys.readouterr().out


def test_a_record_that_does_not_match_is_reported_with_exit_1(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    tampered = tmp_path / "tampered"
    shutil.copytree(reference_run(), tampered)
    att = _episodes(tampered)
    first = att.index[0]
    att.loc[first, "outcome"] = "slipped" if att.loc[first, "outcome"] != "slipped" else "missed"
    att.to_parquet(tampered / "attempts.parquet")
    track, scene, trial = att.loc[first, ["track", "scene", "trial"]]
    capsys.readouterr()
    assert main(["replay", str(tampered), "--track", track, "--scene", str(scene), "--trial", str(trial)]) == 1
    out = capsys.readouterr().out
    assert "differs from the recorded episode: attempt 1: recorded " in out and out.count("\n") == 1
    # Recorded on a CPU with other SIMD kernels: the replay says that this alone can explain it.
    manifest = json.loads((tampered / "manifest.json").read_text())
    manifest["machine"] = {**manifest["machine"], "simd": ["X86_V2"]}
    (tampered / "manifest.json").write_text(json.dumps(manifest))
    assert main(["replay", str(tampered), "--track", track, "--scene", str(scene), "--trial", str(trial)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 2 and out[1].startswith("the run was recorded on another SIMD targets (X86_V2; ")


def test_replay_films_one_attempt(tmp_path: Path) -> None:
    ref = reference_run()
    track, scene, trial = _episodes(ref).iloc[0][["track", "scene", "trial"]]
    whole = replay_episode(ref, track, int(scene), int(trial), video=tmp_path / "all.mp4")
    one = replay_episode(ref, track, int(scene), int(trial), video=tmp_path / "one.mp4", attempt=1)
    assert whole.identical and one.identical
    assert 0 < (tmp_path / "one.mp4").stat().st_size <= (tmp_path / "all.mp4").stat().st_size


@pytest.mark.parametrize("argv, message", [
    (["--track", "nope", "--scene", "1", "--trial", "0"], "has no episode nope scene 1 trial 0 (tracks "),
    (["--track", "general", "--scene", "9", "--trial", "0"], "has no episode general scene 9 trial 0"),
])
def test_an_episode_the_run_does_not_have_is_one_line_and_exit_2(argv: list[str], message: str,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["replay", str(reference_run()), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    with pytest.raises(ReplayError, match="is not a run directory"):
        replay_episode(Path("/nonexistent"), "general", 1, 0)


def test_video_failures_keeps_only_episodes_with_a_failed_attempt(tmp_path: Path) -> None:
    suite = write_suite(tmp_path)
    kinds = set()
    for detector in ("oracle", tiny_config(suite).detector):  # the oracle clears, the default detector fails
        out = tmp_path / detector.replace(":", "_")
        run(tiny_config(suite, detector=detector), out, workers=1, video=True, video_failures_only=True)
        att = _episodes(out)
        failed = set()
        for (t, s, j), g in att.groupby(["track", "scene", "trial"]):
            kinds.add(bool(g.success.all()))
            if not g.success.all():
                failed.add(f"{t}-scene{s:02d}-trial{j:02d}.mp4")
        assert {p.name for p in (out / "videos").glob("*.mp4")} == failed
    assert kinds == {True, False}  # both branches were taken
