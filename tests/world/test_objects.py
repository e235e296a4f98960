"""Procedural objects, materials, convex decomposition cache, mesh folders, MjSpec smoke."""

from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from simbench.world import decomposition, objects
from simbench.world.families import FAMILY_SPECS, SIDE_GRASP_MAX_WIDTH
from simbench.world.families.revolution import revolve_polygon
from simbench.world.materials import MATERIAL_KINDS, sample_material
from simbench.world.mesh_folder import load_mesh_folder

KINDS = MATERIAL_KINDS
# CoACD settings small enough for a test (a 64-face mesh decomposes in ~1 s).
FAST_COACD = {"preprocess_mode": "off", "resolution": 500, "mcts_iterations": 20,
              "mcts_nodes": 10, "max_convex_hull": 6}


@pytest.fixture(autouse=True)
def _tmp_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("SIMBENCH_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def _asset(family: str, kind: str, seed: int = 7) -> objects.ObjectAsset:
    return objects.make_object(family, kind, np.random.default_rng(seed))


def _inside_any(parts: list[trimesh.Trimesh], pts: np.ndarray, tol: float) -> np.ndarray:
    """Whether each point lies inside (within tol of) at least one convex part."""
    ok = np.zeros(len(pts), dtype=bool)
    for p in parts:
        n = p.face_normals
        signed = pts @ n.T - (n * p.triangles[:, 0]).sum(1)
        ok |= signed.max(axis=1) <= tol
    return ok


def _envelope_volume(mesh: trimesh.Trimesh) -> float:
    """Volume enclosed by the outer surfaces (cavities of sealed shells are negative)."""
    return sum(max(c.volume, 0.0) for c in mesh.split(only_watertight=False))


# --- materials ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_material_ranges(kind: str) -> None:
    rng = np.random.default_rng(0)
    for family in list(FAMILY_SPECS) + ["mesh"]:
        m = sample_material(kind, rng, family)
        assert m.kind == kind and 500 <= m.density <= 2700 and 0.5 <= m.friction <= 1.0
        assert all(0 <= c <= 1 for c in m.rgba)
        if kind == "transparent":
            assert 0.15 <= m.rgba[3] <= 0.35 and m.specular >= 0.8
        else:
            assert m.rgba[3] == 1.0
        if kind == "glossy":
            assert m.specular >= 0.7 and m.shininess >= 0.7 and m.reflectance > 0
    with pytest.raises(ValueError):
        sample_material("metallic", rng, "cup")


# --- procedural families -----------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("family", objects.FAMILIES)
def test_family_builds(family: str, kind: str) -> None:
    a = _asset(family, kind)
    v = a.visual
    assert a.family == family and a.material.kind == kind
    assert v.is_watertight and v.is_winding_consistent and v.volume > 0
    assert len(v.faces) <= 3000
    # Object frame: resting face at z = 0, 3-20 cm tall.
    assert abs(v.bounds[0, 2]) < 1e-9 and 0.03 <= v.extents[2] <= 0.20
    # Mass is the visual solid's volume times the material density.
    assert 0.02 <= a.mass <= 0.5
    assert a.mass == pytest.approx(v.volume * a.material.density, rel=1e-6)
    assert a.com.shape == (3,) and a.inertia.shape == (3, 3)
    np.testing.assert_allclose(a.inertia, a.inertia.T, atol=1e-12)
    eig = np.linalg.eigvalsh(a.inertia)
    assert eig.min() > 0 and eig.max() <= eig.sum() - eig.max() + 1e-12  # triangle ineq.
    # Graspable by the 85 mm gripper.
    width = objects.min_horizontal_width(v)
    limit = SIDE_GRASP_MAX_WIDTH if FAMILY_SPECS[family].grasp == "side" else 0.080
    assert width <= limit + 1e-6


@pytest.mark.parametrize("family", objects.FAMILIES)
def test_collision_parts_cover_visual(family: str) -> None:
    a = _asset(family, "general", seed=3)
    parts = a.collision
    assert 1 <= len(parts) <= 60
    assert all(p.is_convex and p.volume > 0 for p in parts)
    # Every point of the visual surface lies inside some part (within 0.5 mm) ...
    pts, _ = trimesh.sample.sample_surface(a.visual, 1500, seed=0)
    pts = np.concatenate([pts, a.visual.vertices])
    assert _inside_any(parts, pts, 5e-4).all()
    # ... and the parts add little volume: walls, or the solid a sealed shell encloses.
    ratio = sum(p.volume for p in parts) / _envelope_volume(a.visual)
    assert 0.95 <= ratio <= 1.2
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    np.testing.assert_allclose([lo, hi], a.visual.bounds, atol=1e-4)


def test_hollow_vessels_are_open_with_real_walls() -> None:
    for family in ("cup", "glass", "bowl", "mug"):
        a = _asset(family, "general")
        p = a.params
        assert 0.002 <= p["wall"] <= 0.005
        # A vertical ray down the axis meets the floor's top surface, not a lid: the
        # visual is a single revolved wall open at the top.
        top = a.visual.vertices[np.abs(a.visual.vertices[:, :2]).max(axis=1) < 1e-9]
        assert np.allclose(np.sort(top[:, 2]), [0.0, p["bottom"]])


def test_determinism_and_variety() -> None:
    a, b = _asset("mug", "glossy", 11), _asset("mug", "glossy", 11)
    np.testing.assert_array_equal(a.visual.vertices, b.visual.vertices)
    np.testing.assert_array_equal(a.collision[3].vertices, b.collision[3].vertices)
    assert a.params == b.params and a.material == b.material
    c = _asset("mug", "glossy", 12)
    assert a.params != c.params


def test_sample_family() -> None:
    rng = np.random.default_rng(0)
    draws = [objects.sample_family(rng, "transparent") for _ in range(300)]
    assert set(draws) <= set(objects.FAMILIES)
    assert draws.count("glass") > draws.count("can")
    assert objects.sample_family(np.random.default_rng(5), "all") in objects.FAMILIES


def test_procedural_collision_cache() -> None:
    stats = decomposition.CACHE_STATS
    first = _asset("bowl", "general", 99)
    hits = stats.hits
    second = _asset("bowl", "general", 99)
    assert stats.hits == hits + 1
    for p, q in zip(first.collision, second.collision, strict=True):
        np.testing.assert_array_equal(p.vertices, q.vertices)


# --- CoACD and mesh folders --------------------------------------------------------


def _notched_disc() -> trimesh.Trimesh:
    """A coarse (8-section) shallow dish: concave, 64 faces."""
    poly = np.array([[0, 0], [0.03, 0], [0.03, 0.05], [0.025, 0.05], [0.025, 0.005],
                     [0, 0.005]])
    return revolve_polygon(poly, sections=8)


def test_coacd_cached() -> None:
    mesh = _notched_disc()
    stats = decomposition.CACHE_STATS
    misses, hits = stats.misses, stats.hits
    t0 = time.perf_counter()
    parts = decomposition.convex_decompose(mesh, **FAST_COACD)
    t1 = time.perf_counter()
    again = decomposition.convex_decompose(mesh, **FAST_COACD)
    t2 = time.perf_counter()
    assert stats.misses == misses + 1 and stats.hits == hits + 1
    assert t2 - t1 < (t1 - t0) / 5
    assert len(parts) >= 2 and all(p.is_convex for p in parts)
    for p, q in zip(parts, again, strict=True):
        np.testing.assert_array_equal(p.vertices, q.vertices)
    assert _inside_any(parts, mesh.vertices, 2e-3).mean() > 0.95


def test_mesh_folder(tmp_path: Path) -> None:
    box_mm = trimesh.creation.box(extents=[40.0, 50.0, 60.0])  # written in millimetres
    box_mm.export(tmp_path / "b_box.stl")
    dish = _notched_disc()
    dish.apply_translation([0.2, -0.1, 0.3])  # off-centre: the loader re-centres it
    dish.export(tmp_path / "a_dish.obj")
    (tmp_path / "notes.txt").write_text("not a mesh")
    assets = load_mesh_folder(tmp_path, "transparent", np.random.default_rng(0),
                              **FAST_COACD)
    assert [a.name for a in assets] == ["a_dish", "b_box"]
    dish_a, box_a = assets
    np.testing.assert_allclose(box_a.visual.extents, [0.04, 0.05, 0.06], atol=1e-9)
    assert box_a.params["scale"] == 0.001 and dish_a.params["scale"] == 1.0
    for a in assets:
        lo, hi = a.visual.bounds
        np.testing.assert_allclose([lo[2], lo[0] + hi[0], lo[1] + hi[1]], 0.0, atol=1e-9)
        assert a.visual.is_watertight and a.collision
        assert a.mass == pytest.approx(a.visual.volume * a.material.density, rel=1e-6)
        assert a.material.kind == "transparent" and a.mass <= 0.5


# --- MuJoCo ------------------------------------------------------------------------


def _mesh_world_vertices(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    mesh = model.geom_dataid[geom]
    adr, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    rot = data.geom_xmat[geom].reshape(3, 3)
    return model.mesh_vert[adr:adr + n] @ rot.T + data.geom_xpos[geom]


def test_mujoco_smoke() -> None:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    assets, poses = [], []
    for i, family in enumerate(objects.FAMILIES):
        a = _asset(family, KINDS[i % 3], seed=i)
        pos = np.array([0.12 * (i - 4), 0.05 * (i % 2), 0.001])
        yaw = 0.3 * i
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
        objects.add_object_to_spec(spec, a, f"obj{i}", pos, quat)
        assets.append(a)
        poses.append((pos, quat))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for i, a in enumerate(assets):
        body = model.body(f"obj{i}")
        assert model.body_mass[body.id] == pytest.approx(a.mass)
        np.testing.assert_allclose(np.sort(model.body_inertia[body.id]),
                                   np.linalg.eigvalsh(a.inertia), rtol=1e-6)
        rot = data.xmat[body.id].reshape(3, 3)
        np.testing.assert_allclose(data.xipos[body.id], rot @ a.com + data.xpos[body.id],
                                   atol=1e-9)
        vis = model.geom(f"obj{i}_visual")
        assert vis.group[0] == (2 if a.material.kind == "transparent" else 1)
        assert vis.contype[0] == 0 and vis.conaffinity[0] == 0
        meshes = [a.visual] + a.collision
        names = [f"obj{i}_visual"] + [f"obj{i}_collision{k}" for k in range(len(a.collision))]
        for mesh, name in zip(meshes, names, strict=True):
            g = model.geom(name)
            if name != names[0]:
                assert g.group[0] == 3 and g.condim[0] == 4 and g.margin[0] == 0
                assert g.friction[0] == pytest.approx(a.material.friction)
            # MuJoCo re-centred the mesh; its geom must still sit where the vertices say.
            want = mesh.vertices @ rot.T + data.xpos[body.id]
            dist, _ = cKDTree(want).query(_mesh_world_vertices(model, data, g.id))
            assert dist.max() < 1e-6
    start = data.xpos.copy()
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    for i in range(len(assets)):
        b = model.body(f"obj{i}").id
        assert np.linalg.norm(data.xpos[b] - start[b]) < 0.005  # rests where dropped
        assert data.xpos[b][2] > -0.001  # not sinking into the plane
        assert np.linalg.norm(data.cvel[b]) < 0.01


def test_mesh_folder_open_mesh_uses_hull(tmp_path: Path) -> None:
    can = trimesh.creation.cylinder(radius=0.03, height=0.08, sections=12)
    can.update_faces(can.face_normals[:, 2] < 0.9)  # drop the top cap: a big hole
    can.remove_unreferenced_vertices()
    can.export(tmp_path / "open.stl")
    with pytest.warns(UserWarning, match="convex hull"):
        (a,) = load_mesh_folder(tmp_path, rng=np.random.default_rng(1), **FAST_COACD)
    assert not a.params["watertight"]
    hull_volume = a.visual.convex_hull.volume
    assert hull_volume == pytest.approx(np.pi * 0.03**2 * 0.08, rel=0.05)
    assert a.mass == pytest.approx(min(hull_volume * a.material.density, 0.5), rel=1e-6)
