"""The detector protocol end to end: the wire format, exec:/remote: detectors and their faults,
sealed runs that match in-process ones, and a probe that finds the simulator only in-process."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
from pathlib import Path

import mujoco
import numpy as np
import pytest
from runner_helpers import EXAMPLES, assert_same_tables, reference_run, run, tiny_config, write_suite

from simbench.api.detector import Observation
from simbench.api.registry import get_detector
from simbench.harness.detector_call import call_detector
from simbench.protocol import wire
from simbench.protocol.remote import RemoteDetector, RemoteDetectorError, sealed_spec

HERE = Path(__file__).resolve().parent
FAULTY = f"exec:{sys.executable} {HERE / 'fault_server.py'}"


def _obs(seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.4, 0.6, (48, 64)).astype(np.float32)
    K = np.array([[60.0, 0, 32], [0, 60.0, 24], [0, 0, 1]])
    return Observation(rgb=rng.integers(0, 255, (48, 64, 3), dtype=np.uint8), depth=depth, K=K,
                       world_T_cam=np.eye(4))


def test_messages_round_trip_and_malformed_input() -> None:
    a, b = socket.socketpair()
    arrays = {"rgb": np.arange(24, dtype=np.uint8).reshape(2, 4, 3), "depth": np.ones((2, 4), np.float32),
              "K": np.eye(3)}
    wire.send_message(a, {"type": "detect", "x": 1}, arrays)
    header, got = wire.recv_message(b)
    assert header == {"type": "detect", "x": 1}
    for k, v in arrays.items():
        assert got[k].dtype == v.dtype and np.array_equal(got[k], v)
    a.sendall(b"GET / HTTP/1.1\r\n")
    with pytest.raises(wire.ProtocolError, match="not a simbench-detector message"):
        wire.recv_message(b)
    a, b = socket.socketpair()  # a fresh stream: the rest of that request is still unread
    head = json.dumps({"type": "x", "arrays": [["p", "|O", [1]]]}).encode()
    a.sendall(wire.MAGIC + len(head).to_bytes(4, "big") + head)
    with pytest.raises(wire.ProtocolError, match="not allowed"):
        wire.recv_message(b)
    with pytest.raises(ValueError, match="bad detector address"):
        wire.parse_address("nowhere")


def test_remote_detector_matches_in_process(tmp_path: Path) -> None:
    """remote:ADDR to a served registry detector: the same grasps, bit for bit, per connection."""
    from simbench.protocol.host import HostedDetector

    address = f"unix:{tmp_path / 'det.sock'}"
    threading.Thread(target=wire.serve, args=(lambda: HostedDetector("antipodal"), address), daemon=True).start()
    local = get_detector("antipodal")
    obs = Observation(**{k: getattr(_scene_obs(), k) for k in ("rgb", "depth", "K", "world_T_cam")})
    for _ in range(50):  # the server thread binds the socket
        try:
            remote = get_detector(f"remote:{address}")
            break
        except RemoteDetectorError:
            threading.Event().wait(0.05)
    assert remote.name == "antipodal" and remote.server["version"] == wire.VERSION
    for seed in (1, 2):
        local.reset(seed)
        remote.reset(seed)
        np.testing.assert_array_equal(local.detect(obs).array, remote.detect(obs).array)
    remote.close()


def _scene_obs() -> Observation:
    from frames import rendered_frame

    return rendered_frame("general", 1)


def test_exec_server_that_crashes_is_restarted() -> None:
    det = RemoteDetector(f"{FAULTY} crash3")
    det.reset(5)
    results = [call_detector(det, _obs(), 20.0) for _ in range(5)]
    kinds = [r.kind for r in results]
    assert kinds == ["ok", "ok", "raised", "ok", "ok"], [r.error for r in results]
    assert "exited with status 3" in results[2].error and "\n" not in results[2].error
    # The restarted server got the episode's seed again: its score says so.
    assert results[3].grasps is not None and results[3].grasps.array[0, 0] == pytest.approx(1 / 6)
    det.close()


def test_hung_server_is_killed_after_the_timeout() -> None:
    det = RemoteDetector(f"{FAULTY} hang2")
    det.reset(0)
    first_pid = det.server["pid"]
    results = [call_detector(det, _obs(), 2.0) for _ in range(3)]
    assert [r.kind for r in results] == ["ok", "timeout", "ok"]
    assert det.server["pid"] != first_pid  # a new server process answered the third call
    with pytest.raises(ProcessLookupError):
        os.kill(first_pid, 0)
    det.close()


@pytest.mark.parametrize("mode, message", [("garbage2", "failed"), ("shape", "(N, 17) grasp rows")])
def test_garbage_and_wrong_shapes_are_detector_errors(mode: str, message: str) -> None:
    det = RemoteDetector(f"{FAULTY} {mode}")
    results = [call_detector(det, _obs(), 20.0) for _ in range(3)]
    bad = [r for r in results if r.kind != "ok"]
    assert bad and all(message in r.error for r in bad), [r.error for r in results]
    if mode == "garbage2":
        assert [r.kind for r in results] == ["ok", "raised", "ok"]
    det.close()


def test_wrong_version_and_privileged_are_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(RemoteDetectorError, match=r"speaks simbench-detector/99, simbench speaks /1"):
        RemoteDetector(f"{FAULTY} version")
    r = subprocess.run([sys.executable, "-m", "simbench", "run", "--detector", "oracle", "--sealed", "--scenes", "1",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "needs privileged data" in r.stderr and not (tmp_path / "o").exists()
    r = subprocess.run([sys.executable, "-m", "simbench", "run", "--detector", f"{FAULTY} version", "--scenes", "1",
                        "--out", str(tmp_path / "v")], capture_output=True, text=True)
    assert r.returncode == 2 and "simbench-detector/99" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_probe_finds_the_simulator_in_process_and_nothing_sealed(monkeypatch) -> None:
    from probe_detector import Probe

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    # Simulator state held in this process, as a runner worker's scene runtime holds it.
    held = type("SceneRuntime", (), {})()
    held.model, held.data = model, mujoco.MjData(model)
    with pytest.raises(RuntimeError, match="MjData/MjModel in gc; mujoco in sys.modules"):
        Probe().detect(_obs())
    monkeypatch.setenv("PYTHONPATH", str(HERE))
    sealed = get_detector(sealed_spec("probe_detector:Probe"))
    call = call_detector(sealed, _obs(), 60.0)
    assert call.kind == "ok", call.error  # no MjData, no mujoco module, the parent's memory closed
    sealed.close()
    del held


def test_sealed_run_matches_the_in_process_run(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("PYTHONPATH", str(EXAMPLES))
    out = tmp_path / "sealed"
    run(tiny_config(write_suite(tmp_path)), out, workers=1, sealed=True)
    assert_same_tables(reference_run(), out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["detector_info"]["sealed"] and all(s["sealed"] for s in manifest["sessions"])
    assert "sealed: the detector ran in its own process" in (out / "report.md").read_text()


def test_a_run_with_a_crashing_server_completes(tmp_path: Path) -> None:
    """Crashes become detector_error attempts; the episodes without one are those of a clean run."""
    from runner_helpers import tables

    suite = write_suite(tmp_path)
    run(tiny_config(suite, detector=f"{FAULTY} ok"), tmp_path / "clean", workers=1)
    result = run(tiny_config(suite, detector=f"{FAULTY} crash3"), tmp_path / "crash", workers=1)
    assert result.finished == result.total == 4
    (_, eps_c), (att_x, eps_x) = tables(tmp_path / "clean"), tables(tmp_path / "crash")
    hit = att_x[att_x.outcome == "detector_error"]
    assert len(hit) > 0 and hit.error.str.contains("exited with status 3").all()
    keys = ["track", "scene", "trial"]
    faulty = set(map(tuple, hit[keys].values))
    same_c = eps_c[[tuple(k) not in faulty for k in eps_c[keys].values]].reset_index(drop=True)
    same_x = eps_x[[tuple(k) not in faulty for k in eps_x[keys].values]].reset_index(drop=True)
    assert len(same_c) >= 1
    import pandas as pd

    pd.testing.assert_frame_equal(same_c, same_x)


def test_check_can_require_a_sealed_run(tmp_path: Path, monkeypatch) -> None:
    from simbench.evaluation.gate import check_run, write_baseline

    monkeypatch.setenv("PYTHONPATH", str(EXAMPLES))
    sealed = tmp_path / "sealed"
    run(tiny_config(write_suite(tmp_path)), sealed, workers=1, sealed=True)
    write_baseline([reference_run()], tmp_path / "base.json")
    assert not check_run(sealed, tmp_path / "base.json", require_sealed=True).failed
    plain = check_run(reference_run(), tmp_path / "base.json", require_sealed=True)
    assert plain.failed and plain.reason.startswith("the run is not sealed")
    assert not check_run(reference_run(), tmp_path / "base.json").failed
