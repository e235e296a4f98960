"""GA-Grasp training pipeline: targets, dataset, `simbench train ga_grasp`."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from simbench.cli import main
from simbench.dataset.storage import read_view, view_labels
from simbench.detectors.ga_grasp.data import GraspViewDataset, collate
from simbench.detectors.ga_grasp.losses import ga_grasp_loss
from simbench.detectors.ga_grasp.net import GAGraspConfig
from simbench.detectors.ga_grasp.targets import SeedTargeter, build_example, spread_to_views
from simbench.detectors.ga_grasp.train import view_pool
from simbench.nn.grasp_bins import bin_labels, fibonacci_views, viewpoint_to_matrix
from simbench.nn.training import batch_indices

# Coarse labels keep generation at ~2 s on one core (docs/dataset.md: defaults cost minutes).
GEN = ["dataset", "generate", "--scenes", "1", "--views", "2", "--width", "160", "--height", "120",
       "--track", "general", "--workers", "1", "--label-voxel", "0.04", "--label-views", "6",
       "--label-angles", "4"]
TRAIN = ["train", "ga_grasp", "--width-multiplier", "0.25", "--points", "2000", "--seeds", "128",
         "--batch-size", "2", "--device", "cpu", "--quiet"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ds") / "data"
    assert main([*GEN, "--out", str(out)]) == 0
    return out


def _view(dataset: Path) -> tuple[dict, np.ndarray]:
    d = dataset / "general" / "scene_0101"
    v = read_view(d / "view_0000.npz")
    return v, view_labels(np.load(d / "labels.npy"), v).array


def test_bin_labels_recovers_view_angle_depth() -> None:
    V, A, D = 300, 12, 4
    views = fibonacci_views(V, dtype=torch.float64)
    rows = []
    for v, a, d, extra in [(17, 5, 2, 0.0), (200, 0, 0, math.pi), (3, 11, 3, 0.01)]:
        R = viewpoint_to_matrix(-views[v], torch.tensor(a * math.pi / A + extra, dtype=torch.float64))
        rows.append([0.9, 0.05, 0.02, 0.01 * (d + 1), *R.reshape(-1).tolist(), 0.1, 0.0, 0.5, 0])
    lb = bin_labels(np.array(rows), V, A, D)
    assert lb.view.tolist() == [17, 200, 3]
    assert lb.angle.tolist() == [5, 0, 11]  # θ + π is the same parallel-jaw grasp
    assert lb.depth.tolist() == [2, 0, 3]
    # One seed on the labels, one far away.
    st = SeedTargeter([lb], V, A, D, seed_radius=0.02)(torch.tensor([[[0.1, 0.0, 0.5], [1.0, 1.0, 1.0]]]))
    assert st["grasp_score"].shape == (1, 2, A, D)
    assert float(st["view_landscape"][0, 0].max()) == 1.0
    v0 = int(st["view_idx"][0, 0])
    assert v0 in (17, 200, 3)
    assert float(st["grasp_score"][0, 0].max()) == pytest.approx(0.9)
    assert float(st["grasp_width"][0, 0][st["grasp_score"][0, 0] > 0].min()) == pytest.approx(0.05)
    assert float(st["grasp_score"][0, 1].abs().sum() + st["view_landscape"][0, 1].abs().sum()) == 0.0


def test_spread_labels_reach_neighbouring_views_with_their_own_angle() -> None:
    V, A = 300, 12
    views = fibonacci_views(V, dtype=torch.float64)
    v, a = 120, 4
    R = viewpoint_to_matrix(-views[v], torch.tensor(a * math.pi / A, dtype=torch.float64))
    row = [0.9, 0.05, 0.02, 0.02, *R.reshape(-1).tolist(), 0.1, 0.0, 0.5, 0]
    lb = bin_labels(np.array([row]), V, A, 4)
    li, vi, ai = spread_to_views(lb, fibonacci_views(V), A, 0.0)
    assert vi.tolist() == [v] and ai.tolist() == [a]
    li, vi, ai = spread_to_views(lb, fibonacci_views(V), A, 20.0)
    ang = torch.rad2deg(torch.arccos((views[vi] @ views[v]).clamp(-1, 1)))
    assert 3 <= len(vi) <= 20 and float(ang.max()) <= 20.0 + 1e-4  # 300 views: ~12° apart
    assert int(ai[vi == v][0]) == a
    # At a neighbouring view the re-measured angle is the closing axis' angle in that view's frame.
    for u, k in zip(vi.tolist(), ai.tolist()):
        R0 = viewpoint_to_matrix(-views[u], torch.tensor(k * math.pi / A, dtype=torch.float64))
        assert abs(float(R0[:, 1] @ R[:, 1])) >= math.cos(math.radians(20.0 + 180.0 / A / 2 + 1))
    # The targeter counts the label at all of those views.
    st = SeedTargeter([lb], V, A, 4, 0.02, 20.0)(torch.tensor([[[0.1, 0.0, 0.5]]]))
    assert int((st["view_landscape"][0, 0] > 0).sum()) == len(vi)


def test_soft_angle_targets_are_the_score_weighted_cells() -> None:
    A, D = 4, 2
    q = torch.zeros(1, 1, A, D)
    q[0, 0, 1, 0] = q[0, 0, 3, 1] = 1.0  # two equally good angles
    base = {"grasp_preds": torch.zeros(1, 1, A, D, 2)}

    def L_a(s: torch.Tensor, soft: bool) -> float:
        out = {"grasp_preds": torch.stack([s, torch.zeros_like(s)], -1)}
        return float(ga_grasp_loss({**base, **out}, {"grasp_score": q}, soft=soft)["L_a"])

    both = torch.full((1, 1, A, D), -20.0)
    both[0, 0, 1, :] = both[0, 0, 3, :] = 0.0
    first = torch.full((1, 1, A, D), -20.0)
    first[0, 0, 1, :] = 0.0
    # Soft: predicting both tied angles reaches the floor ln 2; one-hot wants index 1 only.
    assert L_a(both, True) == pytest.approx(math.log(2), abs=1e-6)
    assert L_a(first, True) > L_a(both, True) + 5
    assert L_a(first, False) < L_a(both, False)


def test_targets_from_generated_view(dataset: Path) -> None:
    v, lab = _view(dataset)
    assert len(lab) > 0
    ex = build_example(v, lab, num_points=3000, num_views=300, num_angles=12, num_depths=4)
    n = len(ex["coords"])
    assert ex["coords"].shape == (n, 4) and ex["feats"].shape == (n, 9)
    assert ex["voxel_xyz"].shape == (n, 3) and ex["graspable"].shape == (n,)
    assert 0 < int(ex["graspable"].sum()) < n
    assert torch.allclose(ex["feats"][:, 6:9], ex["voxel_xyz"])
    g = ex["graspable"] > 0
    seeds = ex["voxel_xyz"][g][:64][None]
    st = SeedTargeter([ex["labels"]], 300, 12, 4)(seeds)
    M = seeds.shape[1]
    assert st["view_landscape"].shape == (1, M, 300)
    assert st["grasp_score"].shape == st["grasp_width"].shape == (1, M, 12, 4)
    q = st["grasp_score"]
    assert float(q.min()) >= 0 and float(q.max()) <= 1
    pos = q.flatten(2).max(-1).values > 0
    assert bool(pos.any())  # graspable seeds have labels within the seed radius
    assert bool((st["grasp_width"][q > 0] > 0).all())
    assert torch.equal(st["view_idx"][pos], st["view_landscape"].argmax(-1)[pos])
    # Modality ablation zeroes feature groups but keeps the geometry.
    ab = build_example(v, lab, num_points=3000, modalities=("depth",))
    assert float(ab["feats"][:, :6].abs().sum()) == 0.0
    assert torch.equal(ab["voxel_xyz"], ex["voxel_xyz"])


def test_dataset_and_collate(dataset: Path) -> None:
    ds = GraspViewDataset(dataset, "train", GAGraspConfig(num_points=1500))
    assert len(ds) == 2
    b = collate([ds[0], ds[1]])
    assert sorted(set(b["x"].coords[:, 0].tolist())) == [0, 1]
    assert len(b["graspable"]) == len(b["x"]) == len(b["voxel_xyz"])
    assert len(b["labels"]) == 2
    with pytest.raises(ValueError):
        GraspViewDataset(dataset, "test")  # 1 scene: everything is train


def _log_steps(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_track_repeat_oversamples_a_track_per_epoch() -> None:
    tracks = ["general", "transparent", "general", "transparent"]
    assert view_pool(tracks, {}) == [0, 1, 2, 3]
    pool = view_pool(tracks, {"transparent": 2})
    assert pool == [0, 1, 1, 2, 3, 3]
    # One epoch of steps draws every glass view twice and every other view once.
    drawn = [pool[k] for step in range(1, 4) for k in batch_indices(step, 2, len(pool), seed=7)]
    assert sorted(drawn) == [0, 1, 1, 2, 3, 3]


def test_train_cli_resume(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "policy"
    assert main([*TRAIN, "--data", str(dataset), "--out", str(out), "--steps", "3"]) == 0
    for name in ("train_log.csv", "checkpoint.pt", "model.pt", "model_card.md"):
        assert (out / name).is_file(), name
    first = _log_steps(out / "train_log.csv")
    assert [int(r["step"]) for r in first] == [1, 2, 3]
    ck = torch.load(out / "checkpoint.pt", weights_only=False)
    assert ck["step"] == 3 and set(ck) >= {"model", "optimizer", "config", "settings"}
    # A run killed after logging step 4 but before its checkpoint: that row must go.
    with (out / "train_log.csv").open("a") as f:
        f.write("4,999,0,0,0,0,0,0,0.001,0.1,1,1\n")
    assert main([*TRAIN, "--data", str(dataset), "--out", str(out), "--steps", "5"]) == 0
    rows = _log_steps(out / "train_log.csv")
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4, 5]
    assert rows[:3] == first  # resumed, not restarted
    assert float(rows[3]["loss"]) != 999.0
    for r in rows:
        for k in ("loss", "L_gp", "L_v", "L_a", "L_d", "L_s", "L_w", "lr", "wall_s"):
            assert math.isfinite(float(r[k])), (k, r)
        assert float(r["L_gp"]) > 0 and float(r["L_s"]) > 0
    assert torch.load(out / "checkpoint.pt", weights_only=False)["step"] == 5
    card = (out / "model_card.md").read_text()
    assert str(dataset) in card and "| steps | 5 " in card and "not evaluated" in card
    assert "rgb,normal,depth" in card
    model = torch.load(out / "model.pt", weights_only=False)
    assert model["config"]["width_multiplier"] == 0.25


def test_train_cli_bad_input(dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*TRAIN, "--data", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert main([*TRAIN, "--data", str(dataset), "--out", str(tmp_path / "o"), "--modalities", "rgb,x"]) == 2
    assert main([*TRAIN, "--data", str(dataset), "--out", str(tmp_path / "o"), "--track-repeat", "glass"]) == 2
    assert main([*TRAIN, "--data", str(dataset), "--out", str(tmp_path / "o"),
                 "--track-repeat", "no_such_track=2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and "no_such_track=2" in err[3] and all(e.startswith("simbench: error:") for e in err)
    with pytest.raises(SystemExit) as exc:
        main([*TRAIN, "--data", str(dataset), "--out", str(tmp_path / "o"), "--steps", "0"])
    assert exc.value.code == 2
    # Ablation run records its modalities in the card.
    out = tmp_path / "abl"
    assert main([*TRAIN, "--data", str(dataset), "--out", str(out), "--steps", "1",
                 "--modalities", "depth,normal"]) == 0
    assert "normal,depth" in (out / "model_card.md").read_text()


def test_train_init_starts_from_given_weights_and_resume_keeps_target_settings(
        dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*TRAIN, "--data", str(dataset), "--out", str(a), "--steps", "2"]) == 0
    # A fresh run from a's weights with a negligible learning rate keeps them.
    assert main([*TRAIN, "--data", str(dataset), "--out", str(b), "--steps", "1", "--lr", "1e-12",
                 "--init", str(a / "model.pt")]) == 0
    wa = torch.load(a / "model.pt", weights_only=False)["model"]
    wb = torch.load(b / "model.pt", weights_only=False)["model"]
    convs = [k for k in wa if k.endswith("weight") and wa[k].dim() > 1]
    assert convs and all(torch.allclose(wa[k], wb[k], atol=1e-8) for k in convs)
    assert [int(r["step"]) for r in _log_steps(b / "train_log.csv")] == [1]
    # Resuming with other target settings is refused, in one line.
    capsys.readouterr()
    assert main([*TRAIN, "--data", str(dataset), "--out", str(b), "--steps", "2",
                 "--view-spread-deg", "0"]) == 2
    assert main([*TRAIN, "--data", str(dataset), "--out", str(b), "--steps", "2",
                 "--track-repeat", "general=2"]) == 2
    assert main([*TRAIN, "--data", str(dataset), "--out", str(b), "--steps", "2",
                 "--init", str(tmp_path / "nope.pt")]) == 2
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    assert main([*TRAIN, "--data", str(dataset), "--out", str(tmp_path / "c"), "--steps", "1",
                 "--init", str(junk)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and "view_spread_deg" in err[0] and "track_repeat" in err[1]
    assert "no such file" in err[2] and "not a model file" in err[3]
    assert str(a / "model.pt") in (b / "model_card.md").read_text()
