"""Dataset generation on tiny data: format, labels, resume, determinism, split, CLI."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import simbench  # noqa: F401 - MUJOCO_GL before mujoco
from simbench.api.grasps import GraspSet
from simbench.dataset.generate import GenerateConfig, default_split, generate
from simbench.dataset.labels import LabelParams, label_object, label_rows
from simbench.dataset.storage import read_view, scene_dir, view_labels, view_path

TINY = LabelParams(voxel=0.025, n_views=12, n_angles=6)
CFG = GenerateConfig(tracks=("general",), scenes=(101,), views=2, width=160, height=120, params=TINY)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    # Shared with the other dataset test module (generation resumes: the second is free).
    out = tmp_path_factory.getbasetemp() / "tiny_dataset"
    generate(CFG, out, workers=1, log=lambda s: None)
    return out


def test_layout_and_view_fields(dataset: Path) -> None:
    meta = json.loads((dataset / "meta.json").read_text())
    assert meta["scenes"] == {"general": [101]} and meta["views"] == 2
    sdir = scene_dir(dataset, "general", 101)
    smeta = json.loads((sdir / "scene.json").read_text())
    n_obj = len(smeta["objects"])
    v = read_view(view_path(dataset, "general", 101, 0))
    assert v["rgb"].shape == (120, 160, 3) and v["rgb"].dtype == np.uint8
    assert v["depth"].dtype == np.float32 and v["depth_clean"].shape == (120, 160)
    assert v["normals"].shape == (120, 160, 3) and v["segmentation"].max() < n_obj
    assert v["K"].shape == (3, 3) and v["world_T_cam"].shape == (4, 4)
    assert v["object_poses"].shape == (n_obj, 4, 4)
    # Clean depth sees the table and objects 0.3-0.7 m away; noisy depth differs from it.
    valid = v["depth_clean"] > 0
    assert valid.mean() > 0.9 and 0.2 < np.median(v["depth_clean"][valid]) < 0.8
    assert not np.array_equal(v["depth"], v["depth_clean"])
    assert (v["segmentation"] >= 0).any()


def test_labels_are_graspnet_rows(dataset: Path) -> None:
    sdir = scene_dir(dataset, "general", 101)
    labels = np.load(sdir / "labels.npy")
    assert labels.ndim == 2 and labels.shape[1] == 17 and labels.dtype == np.float64 and len(labels) > 50
    GraspSet.from_array(labels).validate()
    mu = 1.1 - labels[:, 0]
    assert np.all(mu > 0.05) and np.all(mu < 1.05)
    assert np.allclose(np.round(mu * 10), mu * 10, atol=1e-6)           # μ on the 0.1 grid
    assert set(np.round(labels[:, 3], 3)) <= {0.01, 0.02, 0.03, 0.04}
    assert np.all(labels[:, 1] <= 0.085 + 1e-9)
    # World frame: every grasp centre sits on an object, above the table, fingers not under it.
    assert np.all(labels[:, 15] > 0.0)
    view = read_view(view_path(dataset, "general", 101, 0))
    cam = view_labels(labels, view)
    assert len(cam) == len(view["label_index"]) and np.all(cam.translations[:, 2] > 0)


def test_resume_skips_complete_views_and_regenerates_missing(dataset: Path) -> None:
    p0, p1 = view_path(dataset, "general", 101, 0), view_path(dataset, "general", 101, 1)
    before = read_view(p1)
    mtime0 = p0.stat().st_mtime_ns
    p1.unlink()
    summary = generate(CFG, dataset, workers=1, log=lambda s: None)
    assert summary["views"] == 1 and p0.stat().st_mtime_ns == mtime0
    after = read_view(p1)
    for k in ("rgb", "depth", "depth_clean", "segmentation", "world_T_cam", "label_index"):
        assert np.array_equal(before[k], after[k]), k
    assert generate(CFG, dataset, workers=1, log=lambda s: None)["views"] == 0


def test_other_settings_refused(dataset: Path) -> None:
    with pytest.raises(ValueError, match="other settings"):
        generate(GenerateConfig(tracks=("general",), scenes=(101,), views=2, width=320, height=240,
                                params=TINY), dataset, workers=1, log=lambda s: None)


def test_split_is_disjoint_by_scene_index() -> None:
    s = default_split(range(101, 151))
    assert s["train"] == list(range(101, 141)) and s["test"] == list(range(141, 151))
    assert not set(s["train"]) & set(s["test"])


def test_object_labels_cache_and_rows(tmp_path: Path) -> None:
    import trimesh

    from simbench.dataset.labels import load_or_label

    box = trimesh.creation.box([0.04, 0.05, 0.08])
    box.apply_translation([0, 0, 0.04])
    a = load_or_label(box.vertices, box.faces, tmp_path, TINY)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    b = load_or_label(box.vertices, box.faces, tmp_path, TINY)
    assert np.array_equal(a.mu, b.mu) and len(a) > 20
    rows = label_rows(a, object_id=3)
    assert rows.shape == (len(a), 17) and np.all(rows[:, 16] == 3)
    # Most box grasps across parallel faces need no friction: many labels at μ = 0.1.
    assert np.mean(np.isclose(a.mu, 0.1)) > 0.2
    assert np.array_equal(label_object(box.vertices, box.faces, TINY).width, a.width)
