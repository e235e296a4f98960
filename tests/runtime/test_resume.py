"""Crash-safe store and resume: SIGKILL part-way, resume, and get the uninterrupted tables;
torn records; configuration mismatch refused; one writer at a time."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import pytest
from runner_helpers import (
    DETECTOR,
    EXAMPLES,
    assert_same_tables,
    reference_run,
    run,
    tiny_config,
    write_suite,
)

from simbench.api.records import AttemptRecord, EpisodeRecord
from simbench.cli import main
from simbench.runtime.store import (
    STORE_NAME,
    ResultsStore,
    StoredEpisode,
    StoreError,
    TornRecordWarning,
)


def _episode_lines(path):
    return [line for line in path.read_bytes().split(b"\n") if b'"type":"episode"' in line]


def test_sigkill_part_way_then_resume_gives_the_uninterrupted_tables(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    suite = write_suite(tmp_path)
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(EXAMPLES), os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "simbench.cli", "run", "--detector", DETECTOR, "--suite", str(suite),
            "--scenes", "2", "--trials", "2", "--workers", "1", "--out", str(out)]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    store = out / STORE_NAME
    deadline = time.monotonic() + 600  # generous: a loaded machine starts the run slowly
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if store.exists() and len(_episode_lines(store)) >= 1:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its worker, mid-episode
    finally:
        proc.wait(30)
    done_before = len(_episode_lines(store))
    assert 1 <= done_before < 4
    rc = main(["run", "--resume", "--out", str(out), "--workers", "2"])
    assert rc == 0
    assert_same_tables(reference_run(), out)
    keys = [tuple(json.loads(line.split(b"\t")[0])["key"]) for line in _episode_lines(store)]
    assert len(keys) == len(set(keys)) == 4  # nothing lost, nothing duplicated
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["sessions"][-1]["restored"] == done_before
    assert manifest["status"]["episodes_done"] == 4


def test_rerun_into_the_same_out_plays_nothing(tmp_path):
    suite = write_suite(tmp_path)
    out = tmp_path / "run"
    first = run(tiny_config(suite, scenes=1, trials=1), out, workers=1)
    again = run(tiny_config(suite, scenes=1, trials=1), out, workers=1)
    assert first.finished == again.finished == 1 and again.stats.pids == set()
    assert len(_episode_lines(out / STORE_NAME)) == 1


def test_resume_under_another_configuration_is_refused_and_writes_nothing(tmp_path, capsys):
    out = reference_run()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    suite = write_suite(tmp_path)
    rc = main(["run", "--detector", DETECTOR, "--suite", str(suite), "--scenes", "2", "--trials", "2",
               "--seed", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "refusing to resume" in err and "seed" in err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main(["run", "--resume", "--out", str(out), "--trials", "3"]) == 2
    assert main(["run", "--resume", "--out", str(tmp_path / "nothing-here")]) == 2
    assert not (tmp_path / "nothing-here").exists()


def _stored(trial: int) -> StoredEpisode:
    ep = EpisodeRecord(track="general", scene=1, trial=trial, seed=0, n_objects=2, attempts=1, successes=1,
                       cleared=False, lost=0, end_reason="max_attempts")
    att = AttemptRecord(track="general", scene=1, trial=trial, attempt=1, detector="d", object="o",
                        outcome="success", success=True, score=0.5)
    miss = AttemptRecord(track="general", scene=1, trial=trial, attempt=2, detector="d", object="",
                         outcome="no_grasp", success=False)  # NaN score/width round-trip
    return StoredEpisode(key=("general", 1, trial), episode=ep, attempts=(att, miss))


def test_torn_trailing_record_is_dropped_with_a_warning(tmp_path):
    with ResultsStore(tmp_path).open("h") as store:
        store.add_episode(_stored(0))
        store.add_episode(_stored(1))
    path = tmp_path / STORE_NAME
    whole = path.read_bytes()
    last = whole.rstrip(b"\n").rfind(b"\n") + 1
    for torn in (whole[: last + 40], whole[:-1], whole[:-10] + b"\n"):  # cut short, no newline, bad CRC
        path.write_bytes(torn)
        with pytest.warns(TornRecordWarning, match="torn trailing record"):
            store = ResultsStore(tmp_path).open("h")
        assert sorted(store.episodes) == [("general", 1, 0)] and store.dropped == 1
        assert path.read_bytes() == whole[:last]  # truncated to the last good record
        store.add_episode(_stored(1))
        store.close()
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            again = ResultsStore(tmp_path).open("h")
        assert sorted(again.episodes) == [("general", 1, 0), ("general", 1, 1)]
        assert repr(again.episodes[("general", 1, 1)]) == repr(_stored(1))  # NaN-safe equality
        again.close()


def test_corrupt_middle_record_is_skipped_and_later_ones_kept(tmp_path):
    with ResultsStore(tmp_path).open("h") as store:
        for trial in range(3):
            store.add_episode(_stored(trial))
    path = tmp_path / STORE_NAME
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b'"trial":1', b'"trial":7')  # CRC no longer matches
    path.write_bytes(b"\n".join(lines))
    with pytest.warns(TornRecordWarning, match="corrupt record"):
        store = ResultsStore(tmp_path).open("h")
    assert sorted(store.episodes) == [("general", 1, 0), ("general", 1, 2)]
    store.close()


def test_one_writer_at_a_time_and_the_config_hash_guard(tmp_path):
    store = ResultsStore(tmp_path).open("h")
    with pytest.raises(StoreError, match="another simbench run"):
        ResultsStore(tmp_path).open("h")
    store.close()
    with pytest.raises(StoreError, match="configuration"):
        ResultsStore(tmp_path).open("other")


WEIGHTED_PLUGIN = '''
from pathlib import Path
from my_detector import TopDownCentre


class Weighted(TopDownCentre):
    """TopDownCentre that "loads" a weights file (its bytes are ignored)."""

    def __init__(self, weights):
        self.weights = Path(weights)
        self.weights.read_bytes()
'''


def test_resume_after_the_weights_changed_is_refused(tmp_path, monkeypatch, capsys):
    """A learned detector's weights digest is part of the configuration: retrained weights in
    the same --out must not be mixed with the episodes of the old ones."""
    (tmp_path / "weighted_plugin.py").write_text(WEIGHTED_PLUGIN)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    monkeypatch.syspath_prepend(str(tmp_path))
    weights = tmp_path / "model.pt"
    weights.write_bytes(b"first model")
    suite = write_suite(tmp_path)
    out = tmp_path / "run"
    argv = ["run", "--detector", f"weighted_plugin:Weighted[weights={weights}]", "--suite", str(suite),
            "--scenes", "1", "--trials", "1", "--workers", "1", "--out", str(out)]
    assert main(argv) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["config"]["hashed"]["detector_weights"]) == 16
    assert main(argv) == 0  # same weights: resumes, plays nothing
    capsys.readouterr()
    weights.write_bytes(b"retrained model")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "refusing to resume" in err and "detector_weights" in err
    assert len(_episode_lines(out / STORE_NAME)) == 1
