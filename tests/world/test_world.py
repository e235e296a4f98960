"""The assembled world: scenes settle, trials are deterministic, `simbench scene` writes its files."""

import mujoco
import numpy as np
import pytest

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.cli import main
from simbench.harness.episode import SceneRuntime, _State, observe
from simbench.world.layout import max_penetration, object_positions, object_speeds
from simbench.world.scene import build_scene, scene_assets
from simbench.world.suite import SuiteError, load_suite, parse_suite
from simbench.world.trial import start_trial


@pytest.fixture(scope="module")
def suite():
    return load_suite("table4")


def test_table4_mirrors_seed_table4(suite):
    assert suite.track("transparent").objects == (7, 7, 7, 7, 6, 8, 8)
    assert suite.track("general").objects == (7, 7, 7, 6, 6, 8, 7)
    assert all(a.material.kind == "transparent" for a in scene_assets(suite, "transparent", 1))
    assert all(a.material.kind in ("general", "glossy") for a in scene_assets(suite, "general", 2))
    # Scenes past the listed ones draw their count from extra_objects.
    n = len(scene_assets(suite, "general", 12))
    assert 6 <= n <= 8


def test_scene_object_set_is_a_function_of_the_scene(suite):
    a = scene_assets(suite, "general", 3)
    b = scene_assets(suite, "general", 3)
    c = scene_assets(suite, "general", 4)
    assert [x.family for x in a] == [x.family for x in b]
    assert all(np.array_equal(x.visual.vertices, y.visual.vertices) for x, y in zip(a, b))
    assert [x.params for x in a] != [x.params for x in c]


@pytest.mark.parametrize("track,scene", [("transparent", 6), ("general", 1), ("general", 6)])
def test_objects_settle_at_rest_inside_workspace(suite, track, scene):
    sm = build_scene(suite, track, scene)
    data = mujoco.MjData(sm.model)
    result, _ = start_trial(sm, data, suite, trial=0, seed=0)
    assert result.sim_time <= 2.0 + 1e-9
    assert result.outside == ()
    assert object_speeds(sm, data).max() < 0.01
    assert max_penetration(sm, data) < 0.002
    pos = object_positions(sm, data)
    assert suite.workspace.contains(pos[:, :2]).all()
    assert (pos[:, 2] > -0.01).all()


def test_same_seeds_same_poses_and_images(suite):
    rt = SceneRuntime.build(suite, "transparent", 2)
    try:
        frames = []
        for _ in range(2):
            _, seeds = start_trial(rt.scene, rt.data, suite, trial=1, seed=7)
            state = _State(active=np.ones(len(rt.scene.info.objects), dtype=bool))
            obs, _ = observe(rt, np.random.default_rng(seeds.noise), state, privileged=False)
            frames.append((object_positions(rt.scene, rt.data), rt.data.xquat.copy(), obs.rgb, obs.depth))
        (p1, q1, rgb1, d1), (p2, q2, rgb2, d2) = frames
        assert np.array_equal(p1, p2) and np.array_equal(q1, q2)
        assert np.array_equal(rgb1, rgb2) and np.array_equal(d1, d2)
        # A different trial is a different layout.
        start_trial(rt.scene, rt.data, suite, trial=2, seed=7)
        assert not np.allclose(object_positions(rt.scene, rt.data), p1)
    finally:
        rt.close()


def test_scene_command_writes_files(tmp_path):
    out = tmp_path / "scene"
    assert main(["scene", "--suite", "table4", "--track", "general", "--scene", "2", "--out", str(out)]) == 0
    for name in ("rgb.png", "depth.png", "depth.npy", "scene.xml", "scene.mjb", "qpos.npy"):
        assert (out / name).stat().st_size > 0, name
    depth = np.load(out / "depth.npy")
    assert depth.dtype == np.float32 and depth.shape == (480, 640)
    # The saved model and state reproduce the scene outside simbench.
    model = mujoco.MjModel.from_binary_path(str(out / "scene.mjb"))
    qpos = np.load(out / "qpos.npy")
    assert qpos.shape == (model.nq,)
    xml_model = mujoco.MjModel.from_xml_string((out / "scene.xml").read_text())
    assert xml_model.nbody == model.nbody


def test_bad_suites_are_one_line_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[suite]\nname = 'x'\n[tracks.a]\nobjects = [3, -1]\n")
    with pytest.raises(SuiteError, match="objects"):
        load_suite(bad)
    with pytest.raises(SuiteError, match="unknown key"):
        parse_suite({"suite": {"name": "x"}, "workspace": {"sise": [1, 1]}, "tracks": {"a": {}}})
    bad.write_text("[suite\n")
    assert main(["scene", "--suite", str(bad), "--out", str(tmp_path / "o")]) == 2


def test_a_folder_of_user_meshes_is_an_object_set(tmp_path, monkeypatch):
    import trimesh

    monkeypatch.setenv("SIMBENCH_CACHE", str(tmp_path / "cache"))
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.box(extents=(0.05, 0.04, 0.07)).export(meshes / "block.stl")
    trimesh.creation.cylinder(radius=0.03, height=0.09, sections=24).export(meshes / "tin.obj")
    suite = parse_suite({"suite": {"name": "mine"},
                         "tracks": {"mine": {"objects": [3], "mesh_folder": str(meshes),
                                             "materials": {"glossy": 1.0}}}})
    sm = build_scene(suite, "mine", 1)
    assert len(sm.info.objects) == 3
    assert all(o.material == "glossy" for o in sm.info.objects)
    data = mujoco.MjData(sm.model)
    result, _ = start_trial(sm, data, suite, trial=0, seed=0)
    assert result.outside == ()
