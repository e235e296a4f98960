"""GraspNet-style AP: precision curve, selection rules, and sanity figures on tiny data."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import simbench  # noqa: F401
from simbench.api.grasps import GraspSet
from simbench.dataset.generate import GenerateConfig, generate
from simbench.dataset.labels import LabelParams
from simbench.dataset.protocol import SceneGeometry
from simbench.evaluation.ap import (
    evaluate_dataset,
    evaluate_grasps,
    format_table,
    precision_curve,
    select_grasps,
)

TINY = LabelParams(voxel=0.025, n_views=12, n_angles=6)


def test_precision_curve_counts_missing_grasps_as_failures() -> None:
    s = np.ones((5, 6), dtype=bool)
    c = precision_curve(s, top_k=10)
    assert c[4, 0] == 1.0 and c[9, 0] == pytest.approx(0.5)
    assert c.mean() == pytest.approx(np.mean([min(k, 5) / k for k in range(1, 11)]))


def test_selection_nms_and_per_object_cap() -> None:
    rows = np.zeros((30, 17))
    rows[:, 4:13] = np.eye(3).ravel()
    rows[:, 0] = np.linspace(1, 0.1, 30)
    rows[:, 13] = np.arange(30) * 0.05          # 5 cm apart: no suppression
    rows[1, 13] = rows[0, 13] + 0.01            # 1 cm from the best, same rotation: suppressed
    owner = np.where(np.arange(30) < 20, 0, 1)
    take = select_grasps(rows, owner, top_k=50, per_object=10)
    assert 1 not in take and take[0] == 0
    assert np.sum(owner[take] == 0) == 10 and np.sum(owner[take] == 1) == 10


def _box_scene() -> SceneGeometry:
    box = trimesh.creation.box([0.04, 0.06, 0.08])
    box.apply_translation([0, 0, 0.04])
    pose = np.eye(4)
    pose[:3, 3] = [0.5, 0.0, 0.0]
    return SceneGeometry.build([(box.vertices, box.faces)], pose[None], np.array([0]), 0.0)


def test_evaluate_grasps_success_collision_and_empty() -> None:
    geo = _box_scene()
    R = np.stack([[0, 0, -1], [1, 0, 0], [0, -1, 0]], 1).astype(float)   # down, close along x
    t = np.array([[0.5, 0, 0.08], [0.5, 0, 0.08], [0.5, 0.0, 0.3]])
    g = GraspSet.from_components([0.9, 0.8, 0.7], [0.06, 0.03, 0.06], np.stack([R] * 3), t,
                                 depths=0.02)
    # Two grasps at one spot are NMS duplicates: move the second 5 cm along y, off the box edge.
    g = GraspSet.from_array(np.vstack([g.array[0], g.array[1] + np.r_[np.zeros(14), 0.05, 0, 0],
                                       g.array[2]]))
    success, stats = evaluate_grasps(geo, g, np.eye(4), per_object=0)
    assert success.shape == (3, 6)
    assert success[0].all()                      # across the parallel faces
    assert not success[1].any() and not success[2].any()
    assert stats["empty"] >= 1


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    # Shared with the other dataset test module (generation resumes: the second is free).
    out = tmp_path_factory.getbasetemp() / "tiny_dataset"
    cfg = GenerateConfig(tracks=("general",), scenes=(101,), views=2, width=160, height=120, params=TINY)
    generate(cfg, out, workers=1, log=lambda s: None)
    return out


def test_ground_truth_labels_score_high_and_random_near_zero(tiny: Path) -> None:
    gt = evaluate_dataset("labels", tiny, split="all")[0]
    rnd = evaluate_dataset("random", tiny, split="all")[0]
    assert gt.views == 2 and gt.ap() >= 90.0
    assert rnd.ap() < 5.0
    # Per-view APs (what paired comparisons use) average to the track AP.
    assert len(gt.view_aps()) == 2 and np.isclose(np.mean(gt.view_aps()), gt.ap())
    table = format_table([gt, rnd])
    assert "AP_0.8 %" in table and "labels" in table and "random" in table


def test_eval_ap_cli(tiny: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "simbench.cli", "eval-ap", "--detector", "labels,random",
                        "--data", str(tiny), "--split", "all"], check=False, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Track general" in r.stdout and "Methods" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "simbench.cli", "eval-ap", "--detector", "nope",
                          "--data", str(tiny)], check=False, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "unknown detector" in bad.stderr
    # A split without views is an error naming what the dataset has, never a table of 0.00.
    split = json.loads((tiny / "split.json").read_text())["general"]
    empty = next(s for s in ("train", "test") if not split.get(s))
    none = subprocess.run([sys.executable, "-m", "simbench", "eval-ap", "--detector", "random", "--data", str(tiny),
                           "--split", empty], check=False, capture_output=True, text=True, timeout=120)
    assert none.returncode == 2 and none.stdout == "" and len(none.stderr.strip().splitlines()) == 1
    assert f"no views in split {empty!r}" in none.stderr and "general" in none.stderr
