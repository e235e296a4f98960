"""GG-CNN / GR-ConvNet (simbench/detectors/planar/): label → map conversion, decoding, training, detectors.

Synthetic cases use a camera 0.5 m above the table looking straight down (OpenCV axes),
K with fx = fy = 615 at 640 × 480, like tests/test_antipodal.py. The shipped-weights tests
run on a real rendered wrist frame (tests/frames.py).
"""
from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from simbench.api.grasps import GraspSet
from simbench.dataset.labels import label_object, label_rows
from simbench.dataset.storage import atomic_json, write_view
from simbench.detectors.planar.crops import centre_crop, depth_input, inpaint_depth
from simbench.detectors.planar.data import PlanarViewDataset
from simbench.detectors.planar.decode import decode_maps
from simbench.detectors.planar.nets import NetConfig, build_net
from simbench.detectors.planar.rectangles import WIDTH_SCALE_PX, planar_from_grasps, render_maps

H, W = 480, 640
FX = 615.0
K = np.array([[FX, 0.0, (W - 1) / 2], [0.0, FX, (H - 1) / 2], [0.0, 0.0, 1.0]])
torch.set_num_threads(1)   # small nets on a shared machine: one thread is faster under load


def top_down(theta: float, t: tuple[float, float, float], width: float,
             tilt: float = 0.0, score: float = 1.0) -> GraspSet:
    """One camera-frame grasp: approach e_z tilted by ``tilt`` about the closing axis,
    closing axis at image angle ``theta``."""
    c = np.array([np.cos(theta), np.sin(theta), 0.0])
    z0 = np.cross([0.0, 0.0, 1.0], c)
    a = np.cos(tilt) * np.array([0.0, 0.0, 1.0]) + np.sin(tilt) * z0
    R = np.stack([a, c, np.cross(a, c)], axis=1)
    return GraspSet.from_components([score], [width], R[None], np.array([t]))


def test_label_to_planar_numbers() -> None:
    g = GraspSet.concatenate([top_down(np.radians(30), (0.05, -0.02, 0.5), 0.06),
                              top_down(np.radians(30), (0.05, -0.02, 0.5), 0.06, np.radians(20)),
                              top_down(np.radians(30), (0.05, -0.02, 0.5), 0.06, np.radians(40))])
    p = planar_from_grasps(g, K)
    assert len(p) == 2                                       # the 40°-tilted approach is dropped
    assert p.u[0] == pytest.approx(FX * 0.05 / 0.5 + 319.5)  # 380.99
    assert p.v[0] == pytest.approx(FX * -0.02 / 0.5 + 239.5)  # 214.9
    assert np.degrees(p.theta[0]) == pytest.approx(30.0)
    assert p.width_px[0] == pytest.approx(0.06 * FX / 0.5)   # 73.8 px
    # the closing axis at 120° is the same parallel-jaw grasp at −60°
    q = planar_from_grasps(top_down(np.radians(120), (0.0, 0.0, 0.5), 0.04), K)
    assert np.degrees(q.theta[0]) == pytest.approx(-60.0)
    # hidden behind a nearer surface (clean depth 0.45 m at its pixel) → dropped
    depth = np.full((H, W), 0.5, np.float32)
    assert len(planar_from_grasps(g, K, depth)) == 2
    depth[200:230, 370:390] = 0.45
    assert len(planar_from_grasps(g, K, depth)) == 0


def test_render_maps_centre_third() -> None:
    crop = centre_crop(H, W, 300)
    g = top_down(0.0, (0.0, 0.0, 0.5), 0.06)               # horizontal closing axis at the centre
    p = planar_from_grasps(g, K).in_crop(crop)
    m = render_maps(p, 300, jaw_px=10.0)
    c = int(round(p.u[0]))
    r = int(round(p.v[0]))
    length = p.width_px[0] / 3                              # 73.8 · 300/480 / 3 ≈ 15.4 px
    assert m.q[r, c] == 1.0 and m.cos2[r, c] == pytest.approx(1.0) and m.sin2[r, c] == 0.0
    assert m.width[r, c] == pytest.approx(p.width_px[0] / WIDTH_SCALE_PX, rel=1e-6)
    assert m.q[r, c + int(length / 2) + 2] == 0.0 and m.q[r, c + int(length / 2) - 1] == 1.0
    assert m.q[r + 7, c] == 0.0 and m.q[r + 4, c] == 1.0    # jaw 10 px across
    area = m.q.sum()
    assert area == pytest.approx(length * 10.0, rel=0.25)
    # overlapping rectangles: the best-scoring grasp's angle wins
    both = GraspSet.concatenate([top_down(np.radians(45), (0.0, 0.0, 0.5), 0.06, score=0.9),
                                 top_down(0.0, (0.0, 0.0, 0.5), 0.06, score=0.2)])
    m2 = render_maps(planar_from_grasps(both, K).in_crop(crop), 300, jaw_px=10.0)
    assert m2.sin2[r, c] == pytest.approx(1.0) and m2.cos2[r, c] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("size", [300, 224])
def test_decode_round_trip(size: int) -> None:
    crop = centre_crop(H, W, size)
    g = top_down(np.radians(30), (0.05, -0.02, 0.5), 0.06)
    p = planar_from_grasps(g, K).in_crop(crop)
    m = render_maps(p, size, jaw_px=22 * FX / 500 * crop.scale)
    depth = np.full((size, size), 0.5, np.float32)
    out = decode_maps(m.stack(), crop, depth, K, threshold=0.5)
    assert len(out) == 1
    out.validate()
    px = 0.5 / FX / crop.scale                               # one crop pixel at 0.5 m, metres
    assert np.abs(out.translations[0] - [0.05, -0.02, 0.5]).max() <= 1.5 * px
    R = out.rotations[0]
    assert np.allclose(R[:, 0], [0, 0, 1])                   # approach = optical axis
    assert abs(R[:, 1] @ [np.cos(np.radians(30)), np.sin(np.radians(30)), 0]) > np.cos(np.radians(1))
    assert out.widths[0] == pytest.approx(0.06, abs=1e-4)
    assert out.depths[0] == pytest.approx(0.02)


def test_inpaint_and_normalise() -> None:
    d = np.full((60, 80), 0.5, np.float32)
    d[20:30, 30:40] = 0.0
    d[0, 0] = np.nan
    f = inpaint_depth(d)
    assert f.min() == pytest.approx(0.5, abs=1e-3) and np.isfinite(f).all()
    x, metric = depth_input(np.where(np.isnan(d), 0, d).astype(np.float32), centre_crop(60, 80, 30))
    assert x.shape == (30, 30) and np.allclose(x, 0, atol=1e-3)
    assert np.allclose(metric, 0.5, atol=1e-3)
    assert np.all(inpaint_depth(np.zeros((5, 5), np.float32)) == 0)


def test_net_shapes() -> None:
    for cfg, params in ((NetConfig("ggcnn", 1), 62420), (NetConfig("grconvnet", 4, 8), None)):
        net = build_net(cfg)
        y = net(torch.zeros(1, cfg.in_channels, cfg.size, cfg.size))
        assert y.shape == (1, 4, cfg.size, cfg.size)
        if params is not None:
            assert sum(p.numel() for p in net.parameters()) == params  # Morrison et al. 2018


# ------------------------------------------------------------ synthetic dataset + training
def _camera() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.0, 0.0, 0.5]
    return T


def _write_dataset(root: Path) -> None:
    """One scene, two views of a 6 × 4 cm box (top at 5 cm) on a table, labels across it."""
    T = _camera()
    depth = np.full((H, W), 0.5, np.float32)
    u0, v0 = int(319.5 - 0.03 * FX / 0.45), int(239.5 - 0.02 * FX / 0.45)
    depth[v0:480 - v0, u0:640 - u0] = 0.45
    seg = np.where(depth < 0.5, 0, -1).astype(np.int16)
    cam_grasps = GraspSet.concatenate([top_down(np.radians(60), (x, 0.0, 0.45), 0.06)
                                       for x in np.linspace(-0.02, 0.02, 5)])
    R = np.einsum("ij,njk->nik", T[:3, :3], cam_grasps.rotations)
    t = cam_grasps.translations @ T[:3, :3].T + T[:3, 3]
    labels = GraspSet.from_components(cam_grasps.scores, cam_grasps.widths, R, t, object_ids=0).array
    d = root / "general" / "scene_0001"
    d.mkdir(parents=True)
    np.save(d / "labels.npy", labels)
    rgb = np.full((H, W, 3), 90, np.uint8)
    rgb[seg >= 0] = (200, 40, 40)
    for v in range(2):
        noisy = depth.copy()
        noisy[::7, ::5] = 0.0                                  # holes for the inpainting
        write_view(d / f"view_{v:04d}.npz", rgb=rgb, depth=noisy, depth_clean=depth,
                   normals=np.zeros((H, W, 3)), segmentation=seg, K=K, world_T_cam=T,
                   object_poses=np.eye(4)[None], object_ids=np.array([0]),
                   label_index=np.arange(len(labels)))
    atomic_json(d / "scene.json", {"objects": []})
    atomic_json(root / "meta.json", {"format_version": 1})
    atomic_json(root / "split.json", {"rule": "test", "general": {"train": [1], "test": [1]}})


def test_dataset_flip_keeps_angles(tmp_path: Path) -> None:
    _write_dataset(tmp_path)
    ds = PlanarViewDataset(tmp_path, "train", NetConfig("ggcnn", 1))
    assert len(ds) == 2
    x, y = ds.get(0)
    assert x.shape == (1, 300, 300) and y.shape == (4, 300, 300) and float(y[0].max()) == 1.0
    assert ds.n_labels[0] == 5
    for code in (1, 2, 3):
        xf, yf = ds.get(0, code)
        dims = {1: [2], 2: [1], 3: [1, 2]}[code]
        assert torch.equal(xf, torch.flip(x, dims))
        sign = 1.0 if code == 3 else -1.0
        assert torch.allclose(yf[2], sign * torch.flip(y, dims)[2])
        assert torch.equal(yf[[0, 1, 3]], torch.flip(y, dims)[[0, 1, 3]])
    assert float(y[2].abs().max()) > 0.8                       # sin 120° ≠ 0: the sign matters


def test_train_resume_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from simbench.detectors.planar.cli import add_train_command
    from simbench.detectors.planar.train import LOG_FIELDS, train

    data = tmp_path / "ds"
    _write_dataset(data)
    out = tmp_path / "run"
    cfg = NetConfig("ggcnn", 1)
    r1 = train(data, out, cfg, steps=2, batch_size=1, checkpoint_every=1, eval_views=1,
               window=120)
    assert r1.steps == 2 and (out / "model.pt").is_file() and (out / "checkpoint.pt").is_file()
    r2 = train(data, out, cfg, steps=3, batch_size=1, eval_views=1, window=120)
    assert r2.start_step == 2 and r2.steps == 3
    with (out / "train_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [1, 2, 3] and tuple(rows[0]) == LOG_FIELDS
    card = (out / "model_card.md").read_text()
    assert "Morrison" in card and "| steps | 3 (batch size 1, training window 120)" in card and "1 test views" in card
    with pytest.raises(ValueError, match="window"):
        train(data, tmp_path / "w", cfg, steps=1, window=100)   # 100 → 108 through GG-CNN
    with pytest.raises(ValueError, match="different|config"):
        train(data, out, NetConfig("grconvnet", 4, 8), steps=4, batch_size=1)
    parser = argparse.ArgumentParser()
    add_train_command(parser.add_subparsers(), "ggcnn")
    args = parser.parse_args(["ggcnn", "--data", str(tmp_path), "--out", str(tmp_path / "x")])
    assert args.func(args) == 2                                 # not a dataset: exit 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "meta.json" in err


# ------------------------------------------------------------ shipped weights on real frames
def test_detectors_do_not_import_mujoco() -> None:
    code = ("import sys, simbench.detectors.planar.ggcnn, simbench.detectors.planar.grconvnet; "
            "sys.exit(int('mujoco' in sys.modules))")
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


@pytest.mark.parametrize("name", ["ggcnn", "grconvnet"])
def test_shipped_weights_on_rendered_frames(name: str) -> None:
    from frames import fraction_on_objects, rendered_frame

    from simbench.api import get_detector

    det = get_detector(name)
    for track, least in (("general", 0.5), ("transparent", 0.0)):
        obs = rendered_frame(track, 1)
        bare = type(obs)(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam)
        det.detect(bare)                                       # warm-up
        t0 = time.perf_counter()
        gs = det.detect(bare)                                  # no privileged data given
        dt = time.perf_counter() - t0
        gs.validate()
        assert len(gs) > 0, f"{name} found no grasp on {track}"
        frac = fraction_on_objects(gs, obs)
        print(f"{name} {track}: {len(gs)} grasps, {100 * frac:.0f} % on objects, {1000 * dt:.0f} ms")
        assert frac >= least, f"{name} {track}: only {100 * frac:.0f} % of grasps on objects"
        assert dt < 5.0                                       # ≈ 0.1–0.4 s idle; 2 s on a loaded machine
        R = gs.rotations
        assert np.allclose(R[:, :, 0], [0, 0, 1])              # top-down along the optical axis


def test_box_labels_and_their_decode_close_across_the_narrow_side() -> None:
    # A 10 × 4 × 5 cm box on the table, turned 30° about z, seen from 0.5 m straight above:
    # the dataset's labels (docs/dataset.md), their planar rectangles and the grasps decoded
    # from perfect target maps must all close along the box's 4 cm axis, about 4 cm wide.
    yaw = np.radians(30.0)
    box = trimesh.creation.box(extents=(0.10, 0.04, 0.05))
    labels = label_object(np.asarray(box.vertices), np.asarray(box.faces))
    world_T_obj = np.eye(4)
    world_T_obj[:3, :3] = [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]]
    world_T_obj[2, 3] = 0.025
    world_T_cam = np.eye(4)
    world_T_cam[:3, :3] = np.diag([1.0, -1.0, -1.0])   # OpenCV camera looking down
    world_T_cam[2, 3] = 0.525                           # 0.5 m above the box's top
    rows = label_rows(labels, np.linalg.inv(world_T_cam) @ world_T_obj)
    grasps = GraspSet.from_array(rows)
    narrow_cam = world_T_cam[:3, :3].T @ world_T_obj[:3, :3] @ [0.0, 1.0, 0.0]
    planar = planar_from_grasps(grasps, K)
    assert len(planar) >= 10                             # top-down labels exist
    expected = np.arctan2(narrow_cam[1], narrow_cam[0])
    off = np.degrees(np.abs(np.angle(np.exp(2j * (planar.theta - expected)))) / 2)  # mod π
    # Every label is force-closure at μ ≤ 1.2 (closing axis within atan 1.2 = 50° of the
    # faces' normal); the best-scored ones (score = 1.1 − μ) close across within one of the
    # labels' 15° in-plane angle bins (tilted approaches project a little off).
    assert off.max() < 50.0
    best = planar.score >= planar.score.max() - 1e-9
    assert off[best].max() < 15.0
    width_m = planar.width_px * planar.z / FX
    assert 0.04 <= np.median(width_m) <= 0.085
    # Decode perfect maps of the best labels.
    crop = centre_crop(H, W, 300)
    m = render_maps(planar.in_crop(crop), 300, jaw_px=22 * FX / 500 * crop.scale)
    depth = np.full((300, 300), 0.5, np.float32)
    out = decode_maps(m.stack(), crop, depth, K, threshold=0.5)
    assert len(out) >= 1
    closing = out.rotations[:, :, 1]
    assert np.all(np.abs(closing @ narrow_cam) > np.cos(np.radians(15)))
    assert np.all((out.widths >= 0.04) & (out.widths <= 0.085))
