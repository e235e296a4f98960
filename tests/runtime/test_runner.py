"""Runner: scene-affine scheduling, determinism across workers and backends, videos.

The tables (less the ``_s`` timing columns) of the tiny suite's 2 scenes × 2 trials must be
identical for ``--workers 1`` (one process plays all four episodes, reusing each scene's
runtime), ``--workers 2`` (episodes split over processes) and the Ray backend.
"""

from __future__ import annotations

import os
from collections import Counter

import cv2
import pandas as pd
import pytest
from runner_helpers import (
    assert_same_tables,
    reference_result,
    reference_run,
    run,
    tables,
    tiny_config,
    write_suite,
)

from simbench.runtime.scheduler import Scheduler, ray_available


def test_scheduler_keeps_workers_on_their_scene():
    keys = [("general", s, t) for s in (1, 2) for t in range(3)]
    sched = Scheduler(keys)
    busy: Counter = Counter()
    a = sched.take(None, busy)
    busy[a[:2]] += 1
    b = sched.take(None, busy)  # the idle scene, not a second worker on scene 1
    assert a == ("general", 1, 0) and b == ("general", 2, 0)
    assert sched.take(("general", 1), busy) == ("general", 1, 1)
    sched.put_back(("general", 1, 0))  # a retry goes first in its scene
    assert sched.take(("general", 1), busy) == ("general", 1, 0)
    assert sched.take(("general", 1), busy) == ("general", 1, 2)
    busy = Counter({("general", 2): 1})
    assert sched.take(("general", 1), busy) == ("general", 2, 1)  # scene 1 done: help on scene 2
    assert len(sched) == 1


def test_workers_1_and_2_give_identical_tables(tmp_path):
    ref = reference_run()
    result = run(tiny_config(write_suite(tmp_path)), tmp_path / "w2", workers=2)
    assert result.finished == 4 and not result.failures
    assert len(result.stats.pids) == 2  # both workers played episodes
    # Each worker builds a scene at most once (2 workers x 2 scenes); the schedule is work-
    # conserving, so an idle worker may take the last trial of the other worker's scene.
    assert 2 <= result.stats.scene_builds <= 4
    assert_same_tables(ref, tmp_path / "w2")
    att, eps = tables(ref)
    assert list(eps[["scene", "trial"]].itertuples(index=False, name=None)) == [(1, 0), (1, 1), (2, 0), (2, 1)]
    assert att.groupby(["scene", "trial"])["attempt"].apply(list).map(lambda a: a == sorted(a)).all()


def test_one_worker_builds_each_scene_once():
    stats = reference_result().stats  # one worker played 2 scenes × 2 trials
    assert stats.scene_builds == 2 and len(stats.pids) == 1 and stats.worker_deaths == 0


@pytest.mark.skipif(not ray_available(), reason="ray not installed (pip install 'simbench[ray]')")
def test_ray_backend_gives_the_local_pools_tables(tmp_path):
    # Scene 1's two trials on two actors (Ray's start dominates: keep the episodes few).
    out = tmp_path / "ray"
    result = run(tiny_config(write_suite(tmp_path), scenes=1, trials=2), out, workers=2, backend="ray")
    assert result.finished == 2 and not result.failures and result.stats.startup_s > 0
    # Episodes ran in actors, not in the driver. Whether the second actor plays one is a race
    # (actors start one after the other; the first may finish trial 0 before the second is
    # up and take trial 1 too, as a loaded CI machine showed), so the count is not asserted.
    assert os.getpid() not in result.stats.pids and 1 <= len(result.stats.pids) <= 2
    ref_att, ref_eps = tables(reference_run())
    att, eps = tables(out)
    pd.testing.assert_frame_equal(att, ref_att[ref_att.scene == 1].reset_index(drop=True))
    pd.testing.assert_frame_equal(eps, ref_eps[ref_eps.scene == 1].reset_index(drop=True))


def test_video_writes_one_mp4_per_episode_without_changing_results(tmp_path):
    cfg = tiny_config(write_suite(tmp_path), scenes=1, trials=1)
    out = tmp_path / "video"
    run(cfg, out, workers=1, video=True)
    videos = sorted((out / "videos").glob("*.mp4"))
    assert [v.name for v in videos] == ["general-scene01-trial00.mp4"]
    cap = cv2.VideoCapture(str(videos[0]))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = cap.read()
    cap.release()
    assert ok and frames > 10 and frame.shape == (240, 640, 3)  # wrist | outside, 320×240 each
    ref_att, ref_eps = tables(reference_run())
    att, eps = tables(out)
    first = (ref_att.scene == 1) & (ref_att.trial == 0)
    pd.testing.assert_frame_equal(att, ref_att[first].reset_index(drop=True))
    pd.testing.assert_frame_equal(eps, ref_eps.iloc[:1].reset_index(drop=True))


@pytest.mark.parametrize("argv, message", [
    (["--detector", "oracle", "--suite", "{tmp}/bad.toml"], "malformed TOML"),
    (["--detector", "no_such_detector"], "unknown detector"),
    (["--detector", "oracle", "--workers", "0"], "positive integer"),
    (["--detector", "oracle", "--trials", "-2"], "positive integer"),
    (["--detector", "oracle", "--detect-timeout", "-1"], "non-negative"),
    (["--detector", "oracle", "--out", "{tmp}/file.txt"], "is a file"),
    (["--detector", "oracle", "--ray-address", "auto"], "--ray-address needs --backend ray"),
    (["--resume"], "--resume needs --out"),
    ([], "--detector is required"),
])
def test_bad_run_input_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys, argv, message):
    from simbench.cli import main

    (tmp_path / "bad.toml").write_text("[suite\nname = 'x'")
    (tmp_path / "file.txt").write_text("x")
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    try:
        rc = main(["run", *[a.format(tmp=tmp_path) for a in argv]])
    except SystemExit as exc:  # argparse type errors
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
