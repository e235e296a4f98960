"""LocNet + ViewAngleNet (Chu et al., docs/references.md): targets, feasible grasp search, training, shipped weights."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from test_antipodal import BOX, K, camera_pose, placed, pose, render_depth

from simbench.detectors.locnet.search import SearchParams, feasible_grasp_search, heatmap_peaks
from simbench.detectors.locnet.targets import (
    block_normals,
    build_targets,
    class_kernel,
    class_rotations,
    heatmap_target,
    label_classes,
    multi_hot,
    network_input,
    visible_labels,
)
from simbench.geometry.gripper import collision_free, points_between_fingers


def _row(score: float, R: np.ndarray, t: tuple[float, float, float]) -> list[float]:
    return [score, 0.05, 0.02, 0.02, *np.asarray(R).reshape(-1).tolist(), *t, 0]


# ----------------------------------------------------------------------------- targets
def test_heatmap_target_numbers() -> None:
    uv = np.array([[10.0, 20.0], [11.0, 20.0], [30.0, 5.0]])
    H = heatmap_target(uv, np.array([0.8, 0.5, 1.0]), (40, 50), sigma=1.5)
    assert H.shape == (40, 50)
    assert H[20, 10] == pytest.approx(0.8, abs=1e-6)                  # max, not sum
    assert H[20, 11] == pytest.approx(max(0.8 * math.exp(-1 / 4.5), 0.5), abs=1e-6)
    assert H[21, 10] == pytest.approx(0.8 * math.exp(-1 / 4.5), abs=1e-6)
    assert H[5, 30] == pytest.approx(1.0) and H[5, 36] == 0.0          # beyond ⌈3σ⌉ px
    assert H[0, 0] == 0.0 and float(H.max()) == pytest.approx(1.0)


def test_network_input_channels() -> None:
    rgb = np.full((8, 8, 3), 255, np.uint8)
    depth = np.full((8, 8), 0.5, np.float32)
    depth[:4, :4] = 0.0                       # one 4×4 block without depth
    depth[4:, 4:] = 0.6
    x = network_input(rgb, depth, K, scale=4)
    assert x.shape == (8, 2, 2) and x.dtype == np.float32
    assert np.allclose(x[:3], 0.5)
    assert np.allclose(x[4], [[0.0, 1.0], [1.0, 1.0]])                  # valid fraction
    assert np.allclose(x[3], [[0.0, 0.0], [0.0, 1.0]], atol=1e-5)       # (d − median)/0.1


def test_block_normals_of_a_tilted_plane() -> None:
    # Plane n·X = c with n = (sin 30°, 0, −cos 30°): depth along each pixel ray is c / (n·r).
    n = np.array([np.sin(np.pi / 6), 0.0, -np.cos(np.pi / 6)])
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    r = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    depth = (-0.45 / (r @ n)).astype(np.float32)
    N = block_normals(depth.reshape(60, 8, 80, 8).mean((1, 3)), K, 8)
    inner = N[:, 1:-1, 1:-1].reshape(3, -1).T
    assert np.allclose(inner, n, atol=0.02)                           # toward the camera
    assert np.all(N[:, 0] == 0) and np.all(N[:, :, -1] == 0)          # border undefined
    x = network_input(np.zeros((480, 640, 3), np.uint8), depth, K)
    assert np.allclose(x[5:, 1:-1, 1:-1].reshape(3, -1).T, n, atol=0.02)


def test_visible_labels_and_classes_round_trip() -> None:
    depth_clean = np.full((480, 640), 0.5, np.float32)
    R = np.eye(3)[:, [2, 0, 1]]                       # approach +z (along the optical axis)
    rows = np.array([_row(0.9, R, (0.0, 0.0, 0.51)),  # 1 cm behind the surface: reachable
                     _row(0.9, R, (0.0, 0.0, 0.55)),  # 5 cm behind: occluded
                     _row(0.9, R, (2.0, 0.0, 0.5)),   # outside the image
                     _row(0.0, R, (0.0, 0.0, 0.5))])  # score 0
    assert visible_labels(rows, depth_clean, K).tolist() == [True, False, False, False]
    rng = np.random.default_rng(0)
    cls = rng.choice(400, size=30, replace=False)
    Rs = class_rotations(cls, 100, 4)
    assert np.allclose(np.einsum("nji,njk->nik", Rs, Rs), np.eye(3), atol=1e-9)
    rows = np.array([_row(0.5, r, (0.0, 0.0, 0.5)) for r in Rs])
    assert label_classes(rows, 100, 4).tolist() == cls.tolist()       # binning inverts decoding
    # Rotation kernel: same view, next in-plane angle = a 45° turn about the approach.
    k = class_kernel(100, 4, 15.0)
    assert k.shape == (400, 400) and np.allclose(k, k.T) and np.allclose(np.diag(k), 1.0, atol=1e-6)
    assert k[40, 41] == pytest.approx(math.exp(-0.5 * 3.0**2), rel=1e-3)
    assert k[40, 43] == pytest.approx(k[40, 41], rel=1e-3)           # 135° = 45° with fingers swapped
    assert k[40, 42] == pytest.approx(math.exp(-0.5 * 6.0**2), rel=1e-2)


def test_multi_hot_and_build_targets() -> None:
    y = multi_hot(np.array([[5, 5], [20, 20]]), np.array([[5.5, 5.0], [6.0, 6.0], [5.0, 4.0]]),
                  np.array([3, 7, 3]), 10, radius=1.5, label_score=np.array([0.4, 0.9, 0.7]))
    assert y.shape == (2, 10)
    assert y[0].tolist() == [0, 0, 0, pytest.approx(0.7), 0, 0, 0, pytest.approx(0.9), 0, 0]
    assert y[1].sum() == 0
    obs, labels = _box_scene()
    view = {"rgb": obs.rgb, "depth": obs.depth, "depth_clean": obs.depth, "K": K}
    t = build_targets(view, labels)
    assert t.x.shape == (8, 60, 80) and t.heat.shape == (60, 80)     # SCALE = 8
    assert len(t.label_uv) == 1 and t.label_uv[0] == pytest.approx([39.5, 29.5], abs=0.01)
    assert t.heat[29:31, 39:41].min() > 0.5 and t.heat[:, :30].max() == 0.0


# ------------------------------------------------------------------------------ search
def _box_scene() -> tuple[object, np.ndarray]:
    """A 6×6×8 cm box under the camera centre, and one top-down label on its top face."""
    from simbench.api.detector import Observation

    T = camera_pose()
    depth, _ = render_depth([placed(BOX, pose(0.0, 0.0, 0.04, 0.3))], T)
    obs = Observation(rgb=np.zeros((480, 640, 3), np.uint8), depth=depth, K=K, world_T_cam=T)
    R = np.eye(3)[:, [2, 0, 1]]                      # camera frame: approach +z, closing +x
    return obs, np.array([_row(0.9, R, (0.0, 0.0, 0.42))])


def _top_down_class() -> int:
    R = np.eye(3)[:, [2, 0, 1]]
    return int(label_classes(np.array([_row(1.0, R, (0, 0, 0.5))]), 100, 4)[0])


def test_search_box_collision_free_nonempty() -> None:
    obs, _ = _box_scene()
    prob = np.zeros((60, 80))
    prob[29:31, 39:41] = 0.9                         # heatmap peak on the box top
    prob[10, 10] = 0.8                               # and one on the bare table
    c = _top_down_class()

    def q_at(v: np.ndarray, u: np.ndarray) -> np.ndarray:
        q = np.full((len(v), 400), 1e-4)
        q[:, c] = 1.0
        return q

    gs = feasible_grasp_search(obs.depth, K, obs.world_T_cam, prob, q_at, 100, 4, 8, SearchParams())
    gs.validate()
    assert len(gs) >= 1
    poses = gs.to_world(obs.world_T_cam)
    t = poses[:, :3, 3]
    assert np.all(np.abs(t[:, :2]) < 0.03) and np.all(np.abs(t[:, 2] - 0.08) < 0.025)  # on the box
    assert set(np.round(gs.widths, 4)) <= set(SearchParams().widths)
    assert np.all(gs.widths >= 0.06)                 # must open over the 6 cm box
    v, u = np.nonzero(obs.depth > 0)
    z = obs.depth[v, u].astype(float)
    P = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], 1)
    P = P @ obs.world_T_cam[:3, :3].T + obs.world_T_cam[:3, 3]
    P = P[P[:, 2] > 0.005]
    assert collision_free(P, poses, gs.widths, gs.depths, 0.0).all()
    assert (points_between_fingers(P, poses, gs.widths, gs.depths) > 0).all()
    assert np.allclose(poses[:, :3, 0], [0, 0, -1], atol=0.2)  # the class's top-down approach


def test_heatmap_peaks_threshold_and_nms() -> None:
    p = np.zeros((10, 10))
    p[2, 2], p[2, 3], p[7, 7], p[5, 0] = 0.9, 0.8, 0.5, 0.1
    v, u, val = heatmap_peaks(p, 5, threshold=0.2, window=3)
    assert list(zip(v, u)) == [(2, 2), (7, 7)] and val.tolist() == [0.9, 0.5]


# ---------------------------------------------------------------------------- training
GEN = ["dataset", "generate", "--scenes", "1", "--views", "2", "--width", "160", "--height", "120",
       "--track", "general", "--workers", "1", "--label-voxel", "0.04", "--label-views", "6",
       "--label-angles", "4"]


def test_train_resume_card_and_cli(tmp_path: Path) -> None:
    from simbench.cli import main
    from simbench.detectors.locnet.detector import load_locnet
    from simbench.detectors.locnet.net import LocNetConfig
    from simbench.detectors.locnet.train import LOG_FIELDS, train

    data = tmp_path / "ds"
    assert main([*GEN, "--out", str(data)]) == 0
    torch.set_num_threads(1)
    out = tmp_path / "run"
    cfg = LocNetConfig(channels=(8, 16))
    r1 = train(data, out, cfg, steps=2, batch_size=1, checkpoint_every=1)
    assert r1.steps == 2 and (out / "checkpoint.pt").is_file() and (out / "model.pt").is_file()
    r2 = train(data, out, cfg, steps=4, batch_size=1)
    assert r2.start_step == 2 and r2.steps == 4 and math.isfinite(r2.last["loss"])
    with (out / "train_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4] and tuple(rows[0]) == LOG_FIELDS
    with pytest.raises(ValueError, match="other options"):
        train(data, out, LocNetConfig(channels=(8, 8)), steps=5, batch_size=1)
    m = load_locnet(out / "model.pt")
    assert m.config == cfg and not m.training
    # CLI: trains, writes the card; bad input is a one-line error with exit 2.
    assert main(["train", "locnet", "--data", str(data), "--out", str(tmp_path / "cli"),
                 "--steps", "1", "--batch-size", "1", "--eval-views", "1", "--quiet"]) == 0
    card = (tmp_path / "cli" / "model_card.md").read_text()
    assert "Chu, Zhu & Lin" in card and "| steps | 1 " in card and "peak_precision" in card
    bad = subprocess.run([sys.executable, "-m", "simbench.cli", "train", "locnet", "--data",
                          str(tmp_path), "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.strip().count("\n") == 0 and "meta.json" in bad.stderr


# ------------------------------------------------------------ shipped weights on real frames
def test_detector_does_not_import_mujoco() -> None:
    code = "import sys, simbench.detectors.locnet.detector; sys.exit(int('mujoco' in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_shipped_weights_on_rendered_frames() -> None:
    from frames import fraction_on_objects, rendered_frame

    from simbench.api import get_detector

    det = get_detector("locnet")
    for track, least in (("general", 0.6), ("transparent", 0.0)):
        obs = rendered_frame(track, 1)
        bare = type(obs)(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam)
        t0 = time.process_time()                       # CPU time: the test machine is shared
        gs = det.detect(bare)                          # no privileged data given
        dt = time.process_time() - t0
        gs.validate()
        assert len(gs) > 0, f"locnet found no grasp on {track}"
        frac = fraction_on_objects(gs, obs)
        print(f"locnet {track}: {len(gs)} grasps, {100 * frac:.0f} % on objects, {1000 * dt:.0f} ms CPU")
        assert frac >= least, f"locnet {track}: only {100 * frac:.0f} % of grasps on objects"
        assert dt < 3.0
    # The grasp fit (default) re-seats the search's grasps: never shallower, and the same
    # network output without it (fit=false) is the search's own set.
    raw = get_detector("locnet[fit=false]").detect(bare)
    assert len(raw) > 0 and gs.depths.min() >= raw.depths.min() - 1e-9
    assert gs.depths.max() > raw.depths.max()            # some grasps were deepened
