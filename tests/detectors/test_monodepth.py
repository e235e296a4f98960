"""monodepth: plane prior, DepthNet, one training step, `simbench train monodepth`, shipped
weights on a rendered frame, and the RGB-only detector on both tracks."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
import torch
from frames import fraction_on_objects, rendered_frame

from simbench.api import get_detector
from simbench.api.detector import Observation
from simbench.api.weights import policy_path
from simbench.cli import main
from simbench.detectors.monodepth.data import CropSampler, TrainView
from simbench.detectors.monodepth.evaluate import main as evaluate_main
from simbench.detectors.monodepth.geometry import block_mean_depth, plane_prior, scale_intrinsics
from simbench.detectors.monodepth.losses import depth_loss
from simbench.detectors.monodepth.net import DepthNet, DepthNetConfig, normalise_inputs
from simbench.detectors.monodepth.predict import load_depth_model, predict_depth
from simbench.detectors.monodepth.train import train_step

# Coarse labels and 160x120 views keep generation at a few seconds (as tests/test_ga_grasp_train.py).
GEN = ["dataset", "generate", "--scenes", "1", "--views", "2", "--width", "160", "--height", "120",
       "--track", "general", "--workers", "1", "--label-voxel", "0.04", "--label-views", "6",
       "--label-angles", "4"]
TINY = ["--channels", "4,8,8", "--batch-size", "2", "--crop-height", "32", "--crop-width", "48", "--quiet"]
K = np.array([[600.0, 0.0, 319.5], [0.0, 600.0, 239.5], [0.0, 0.0, 1.0]])


def _down(height: float = 0.5) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # OpenCV camera looking straight down
    T[2, 3] = height
    return T


def test_plane_prior_is_the_table() -> None:
    d, hit = plane_prior(K, _down(0.5), 480, 640)
    assert np.allclose(d, 0.5) and hit.all()
    # A tilted camera: every pixel back-projected at its prior depth lies on z = 0.02.
    a = np.deg2rad(30)
    T = _down(0.4)
    T[:3, :3] = T[:3, :3] @ np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    d, hit = plane_prior(K, T, 480, 640, table_z=0.02)
    v, u = np.nonzero(hit > 0)
    X = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)]) * d[v, u]
    assert np.allclose((T[:3, :3] @ X + T[:3, 3:])[2], 0.02, atol=1e-5)
    Ks = scale_intrinsics(K, 2)
    assert Ks[0, 0] == 300 and Ks[0, 2] == pytest.approx(159.5)


def test_block_mean_depth_drops_edges_and_holes() -> None:
    d = np.full((4, 4), 0.5, np.float32)
    d[0, 0] = 0.0          # a hole
    d[2:, 3] = 0.3         # an edge inside the lower-right block
    out = block_mean_depth(d, 2)
    assert out.tolist() == [[0.0, 0.5], [0.5, 0.0]]


def test_crops_must_be_padded_like_the_frame() -> None:
    # The network pads to a multiple of 32; a 120 x 160 frame gets 8 rows, so crops must too.
    view = TrainView(np.zeros((120, 160, 3), np.uint8), np.zeros((120, 160), np.uint16),
                     scale_intrinsics(K, 4), _down(0.5), 0.0)
    x, t = CropSampler([view], (88, 128), seed=0, multiple=32).batch(1, 2)
    assert x.shape == (2, 6, 88, 128) and t.shape == (2, 1, 88, 128)
    assert CropSampler([view], (200, 200), 0, 32).crop_hw == (120, 160)  # the whole frame
    with pytest.raises(ValueError, match="padded differently"):
        CropSampler([view], (80, 112), seed=0, multiple=32)


def test_depthnet_shapes_and_prior_init() -> None:
    torch.manual_seed(0)
    net = DepthNet(DepthNetConfig(channels=(4, 8, 8, 16)))
    d, hit = plane_prior(scale_intrinsics(K, 8), _down(0.45), 60, 80)
    x = normalise_inputs(torch.randint(0, 255, (2, 3, 60, 80)), torch.from_numpy(d)[None, None].repeat(2, 1, 1, 1),
                         torch.from_numpy(hit)[None, None].repeat(2, 1, 1, 1), torch.tensor([0.45, 0.45]))
    assert x.shape == (2, 6, 60, 80)
    y = net(x)
    assert y.shape == (2, 1, 60, 80)  # 60 x 80 is not a multiple of 8: padded and cropped
    assert torch.allclose(torch.exp(y), torch.tensor(0.45), atol=1e-5)  # zero head = bare table
    with torch.no_grad():
        net.head.bias.fill_(1.0)  # every pixel 10 cm above the table: d = 0.45 (1 - 0.1/0.45)
    assert torch.allclose(torch.exp(net(x)), torch.tensor(0.35), atol=1e-5)
    net.head.bias.data.zero_()
    rgb = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    pred = predict_depth(net, rgb, scale_intrinsics(K, 4), _down(0.45))
    assert pred.depth.shape == (120, 160) and pred.depth.dtype == np.float32
    assert np.allclose(pred.mean, 0.45, atol=1e-4) and (pred.depth > 0).all()


def test_one_training_step_reduces_loss_on_a_fixed_batch() -> None:
    torch.manual_seed(0)
    net = DepthNet(DepthNetConfig(channels=(8, 16, 16)))
    d, hit = plane_prior(scale_intrinsics(K, 10), _down(0.5), 48, 64)
    rgb = torch.full((2, 3, 48, 64), 200)
    # The table 2.5 cm higher than the prior assumes (no pixel starts at zero residual, where
    # |Δ| has its kink) and a dark box 12 cm tall on it.
    target = 0.95 * torch.from_numpy(d)[None, None].repeat(2, 1, 1, 1)
    rgb[:, :, 16:32, 20:40] = 40
    target[:, :, 16:32, 20:40] = 0.38
    x = normalise_inputs(rgb, torch.from_numpy(d)[None, None].repeat(2, 1, 1, 1),
                         torch.from_numpy(hit)[None, None].repeat(2, 1, 1, 1), torch.tensor([0.5, 0.5]))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    before = train_step(net, opt, x, target)["loss"]
    net.train()
    with torch.no_grad():
        after = float(depth_loss(net(x), target)["loss"])
    assert before > 0.01 and after < before


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("md") / "data"
    assert main([*GEN, "--out", str(out)]) == 0
    return out


def test_train_command_resumes_and_evaluates(tiny_dataset: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["train", "monodepth", "--data", str(tiny_dataset), "--out", str(out), "--steps", "2", *TINY]) == 0
    for f in ("model.pt", "checkpoint.pt", "train_log.csv", "model_card.md"):
        assert (out / f).is_file(), f
    assert main(["train", "monodepth", "--data", str(tiny_dataset), "--out", str(out), "--steps", "3", *TINY]) == 0
    with (out / "train_log.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["step"]) for r in rows] == [1, 2, 3] and all(np.isfinite(float(r["loss"])) for r in rows)
    assert load_depth_model(out / "model.pt").config.channels == (4, 8, 8)
    # Other options on the same --out, a missing dataset: one-line errors, exit 2.
    assert main(["train", "monodepth", "--data", str(tiny_dataset), "--out", str(out), "--steps", "4",
                 "--lr", "0.01", *TINY]) == 2
    assert main(["train", "monodepth", "--data", str(tmp_path / "none"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("simbench: error:") and "no meta.json" in err[-1]
    card = out / "model_card.md"
    assert evaluate_main(["--data", str(tiny_dataset), "--split", "train", "--weights", str(out / "model.pt"),
                          "--card", str(card)]) == 0
    text = card.read_text()
    assert "## Measured depth error" in text and "| sensor, all |" in text and "Per-step losses" in text


def _object_error(depth: np.ndarray, obs: Observation, kinds: set[str]) -> tuple[float, float]:
    """(AbsRel over covered pixels, share within 1 cm of all pixels) on objects of ``kinds``."""
    p = obs.privileged
    assert p is not None
    ids = [int(i) for i, k in zip(p.object_ids, p.object_kinds) if k in kinds]
    m = np.isin(p.segmentation, ids) & (p.clean_depth > 0)
    gt, d = p.clean_depth[m], depth[m]
    cov = d > 0
    return float(np.mean(np.abs(d[cov] - gt[cov]) / gt[cov])), float(np.mean(np.abs(d - gt) <= 0.01))


def test_shipped_weights_predict_depth_on_rendered_frames() -> None:
    model = load_depth_model(policy_path("monodepth"))
    obs = rendered_frame("general", 1)
    pred = predict_depth(model, obs.rgb, obs.K, obs.world_T_cam)
    # Measured with the shipped weights (111 steps, simbench/policies/monodepth/model_card.md):
    # opaque objects AbsRel 0.048, 32 % of pixels within 1 cm (the sensor: 0.002, 97 %).
    rel, cm = _object_error(pred.depth, obs, {"general", "glossy"})
    assert rel < 0.07 and cm > 0.2, (rel, cm)
    glass = rendered_frame("transparent", 1)
    pred = predict_depth(model, glass.rgb, glass.K, glass.world_T_cam)
    # Glass: AbsRel 0.063, 41 % within 1 cm, where the sensor has 12 % (holes and background).
    rel, cm = _object_error(pred.depth, glass, {"transparent"})
    _, cm_sensor = _object_error(glass.depth, glass, {"transparent"})
    assert rel < 0.09 and cm > 2 * cm_sensor, (rel, cm, cm_sensor)


@pytest.mark.parametrize("track", ["general", "transparent"])
def test_detector_grasps_from_rgb_only_land_on_objects(track: str) -> None:
    obs = rendered_frame(track, 1)
    det = get_detector("monodepth")
    det.reset(0)
    # RGB and camera only: no sensor depth, no ground truth.
    blind = Observation(rgb=obs.rgb, depth=np.zeros_like(obs.depth), K=obs.K, world_T_cam=obs.world_T_cam)
    grasps = det.detect(blind)
    grasps.validate()
    # Measured with the shipped weights (python -m experiments.monodepth_measure): general 24
    # grasps, 83 % on objects; transparent 8 grasps, 88 % (antipodal on the sensor: 34 / 55, 100 %).
    assert len(grasps) >= 5
    assert fraction_on_objects(grasps, obs) >= 0.7, fraction_on_objects(grasps, obs)
