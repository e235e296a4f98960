"""Pick-and-place through physics: IK, translate-then-rotate motions, executor, judge.

One small scene (robot + table + bin + four free objects) is compiled once per module; each
test resets the state, so the whole file runs in a few seconds (each attempt is ~6-9 s of
simulated time, ~0.2-0.3 s of wall time).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simbench.api.grasps import pose_matrix
from simbench.control.contacts import Hit
from simbench.control.executor import (
    ExecutionResult,
    PickPlaceExecutor,
    SimulationError,
)
from simbench.control.motion import (
    MIN_JERK_PEAK,
    Segment,
    SpeedLimits,
    translate_then_rotate,
)
from simbench.harness.judge import in_bin, judge_attempt
from simbench.world import robot
from simbench.world.suite import BinConfig

BIN = BinConfig()  # centre (0.40, 0.42), inner 0.26 x 0.22 m, walls 0.10 m
BOX, CYL = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER
# TCP pointing down, fingers closing along the base y axis: the observation pose's orientation.
R_DOWN = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])


def _quat(axis: str, deg: float) -> list[float]:
    x, y, z, w = Rotation.from_euler(axis, deg, degrees=True).as_quat()
    return [w, x, y, z]


def _rot(axis: str, deg: float) -> np.ndarray:
    return Rotation.from_euler(axis, deg, degrees=True).as_matrix()


# name, geom type, size, position, quat, mass (kg). Default geom mass density otherwise.
OBJECTS = [
    ("box", BOX, [0.03, 0.03, 0.04], [0.50, 0.00, 0.04], [1, 0, 0, 0], 0.3),
    ("cylinder", CYL, [0.03, 0.05, 0], [0.50, -0.15, 0.05], [1, 0, 0, 0], 0.2),
    ("lying", CYL, [0.03, 0.05, 0], [0.62, 0.12, 0.03], _quat("x", 90), 0.2),
    ("box30", BOX, [0.03, 0.03, 0.04], [0.38, -0.05, 0.04], _quat("z", 30), 0.3),
    # A neighbour 3.5 cm beside the box along the closing axis (the open fingers reach 3 cm
    # past the box faces: 1 cm pre-shape clearance + 2 cm of pad and finger).
    ("neighbour", BOX, [0.03, 0.03, 0.04], [0.50, 0.095, 0.04], [1, 0, 0, 0], 0.3),
]
NAMES = [o[0] for o in OBJECTS]


def _scene() -> tuple[mujoco.MjModel, np.ndarray, np.ndarray]:
    spec = robot.robot_spec()
    world = spec.worldbody
    world.add_geom(name="table", type=BOX, size=[0.45, 0.55, 0.02], pos=[0.5, 0.1, -0.02],
                   friction=[0.6, 0.005, 0.0001])
    (bx, by), (hx, hy) = BIN.center, (BIN.inner_size[0] / 2, BIN.inner_size[1] / 2)
    t, h = BIN.wall_thickness, BIN.wall_height
    for name, p, s in [("bin_bottom", [bx, by, t / 2], [hx + t, hy + t, t / 2]),
                       ("bin_xn", [bx - hx - t / 2, by, h / 2], [t / 2, hy + t, h / 2]),
                       ("bin_xp", [bx + hx + t / 2, by, h / 2], [t / 2, hy + t, h / 2]),
                       ("bin_yn", [bx, by - hy - t / 2, h / 2], [hx, t / 2, h / 2]),
                       ("bin_yp", [bx, by + hy + t / 2, h / 2], [hx, t / 2, h / 2])]:
        world.add_geom(name=name, type=BOX, pos=p, size=s)
    for name, kind, size, p, quat, mass in OBJECTS:
        body = world.add_body(name=name, pos=p, quat=quat)
        body.add_freejoint()
        body.add_geom(name=name, type=kind, size=size, mass=mass, friction=[0.8, 0.005, 0.0001])
    model = spec.compile()
    geom_object = np.full(model.ngeom, -1, dtype=np.int32)
    bodies = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in NAMES])
    for i, b in enumerate(bodies):
        geom_object[model.geom_bodyid == b] = i
    return model, geom_object, bodies


@pytest.fixture(scope="module")
def rig() -> tuple[mujoco.MjModel, mujoco.MjData, PickPlaceExecutor, np.ndarray]:
    model, geom_object, bodies = _scene()
    ex = PickPlaceExecutor(model, geom_object, BIN.center, bin_rim_height=BIN.wall_height)
    return model, mujoco.MjData(model), ex, bodies


def _reset(model: mujoco.MjModel, data: mujoco.MjData, ex: PickPlaceExecutor) -> None:
    mujoco.mj_resetData(model, data)
    data.qpos[ex.ids.arm_qpos_adr] = robot.HOME_QPOS
    data.ctrl[ex.ids.arm_actuators] = robot.HOME_QPOS
    robot.set_finger_qpos(model, data, robot.GRIPPER_MAX_OPENING)
    data.ctrl[ex.ids.gripper_actuator] = robot.GRIPPER_MAX_OPENING
    mujoco.mj_step(model, data, nstep=250)  # objects settle on the table (0.5 s)


def _attempt(rig, grasp: np.ndarray, width: float):
    """Reachability check (as the episode loop does), execute, judge."""
    model, data, ex, bodies = rig
    _reset(model, data, ex)
    before = data.xpos[bodies].copy()
    pre = pose_matrix(grasp[:3, :3], grasp[:3, 3] - ex.config.pregrasp_distance * grasp[:3, 2])
    r_pre = ex.ik.solve(pre, robot.HOME_QPOS)
    reachable = r_pre.converged and ex.ik.solve(grasp, r_pre.q).converged
    was = in_bin(before, BIN)
    result = ex.execute(data, grasp, width)
    verdict = judge_attempt(result, was, in_bin(data.xpos[bodies], BIN))
    moved = np.linalg.norm(data.xpos[bodies] - before, axis=1)
    return reachable, result, verdict, moved


def _grasp(name: str, tilt_deg: float = 0.0) -> np.ndarray:
    """Analytic TCP grasp: pads across two opposite faces, 2 cm below the object's top.

    The tilt turns the approach axis about the closing axis (the pads stay on the same faces).
    """
    _, _, size, p, _, _ = OBJECTS[NAMES.index(name)]
    if name == "lying":  # axis along world y: close across it, along world x, at mid-height
        R, z = R_DOWN @ _rot("z", 90), size[0]
    elif name == "box30":
        R, z = R_DOWN @ _rot("z", -30), 2 * size[2] - 0.02
    else:
        R, z = R_DOWN, 2 * (size[2] if name != "cylinder" else size[1]) - 0.02
    return pose_matrix(R @ _rot("y", tilt_deg), np.array([p[0], p[1], z]))


@pytest.mark.parametrize("name,tilt", [("box", 0), ("box", 25), ("cylinder", 0), ("cylinder", 25),
                                       ("lying", 0), ("lying", 20), ("box30", 0), ("box30", 25)])
def test_pick_and_place_success(rig, name: str, tilt: float) -> None:
    reachable, result, verdict, moved = _attempt(rig, _grasp(name, tilt), width=0.06)
    _model, data, ex, _ = rig
    target = NAMES.index(name)
    assert reachable
    assert result.reached and result.blocked_in == ""
    assert result.in_hand_closed == result.in_hand_lifted == result.in_hand_at_bin == (target,)
    assert 0.055 < result.final_opening < 0.061  # stalled on the 60 mm object
    assert verdict.outcome == "success" and verdict.placed == (target,) and verdict.target == target
    assert result.sim_time < 9.5
    others = np.delete(moved, target)
    assert np.all(others < 0.002), others  # nothing else disturbed (incl. the close neighbour)
    # Back at the observation pose, gripper open: ready for the next frame.
    assert np.linalg.norm(data.site_xpos[ex.ids.tcp_site] - ex.home_tcp[:3, 3]) < 0.003
    assert ex.opening(data) > 0.08


def test_phase_timings_add_up(rig) -> None:
    """The per-phase bookkeeping of ``simbench bench attempt`` covers the whole attempt."""
    _model, _data, ex, _ = rig
    ex.timings.phases.clear()
    ex.timings.physics_s = ex.timings.ik_s = 0.0
    _, result, verdict, _ = _attempt(rig, _grasp("box"), width=0.06)
    assert verdict.outcome == "success"
    ph = ex.timings.phases
    assert list(ph) == ["plan", "translate", "rotate", "advance", "close", "lift", "return", "to_bin",
                        "release", "home"]
    assert all(p.count == 1 for p in ph.values())
    assert sum(p.sim_s for p in ph.values()) == pytest.approx(result.sim_time, abs=1e-9)
    assert sum(p.physics_s for p in ph.values()) == pytest.approx(ex.timings.physics_s, rel=1e-9)
    assert sum(p.ik_s for p in ph.values()) == pytest.approx(ex.timings.ik_s, rel=1e-9)
    assert ph["close"].contacts > 0 and ph["plan"].periods == 0


def test_missed_grasp(rig) -> None:
    grasp = _grasp("box")
    grasp[0, 3] += 0.10  # 10 cm beside the box (away from the robot): closes on nothing
    reachable, result, verdict, moved = _attempt(rig, grasp, width=0.06)
    assert reachable and result.reached
    assert result.in_hand_closed == () and result.final_opening < 0.003
    assert verdict.outcome == "missed" and verdict.placed == ()
    assert np.all(moved < 0.002)
    assert result.sim_time < 6.0  # no bin trip for an empty hand


def test_grasp_inside_table_is_collision(rig) -> None:
    grasp = _grasp("box")
    grasp[2, 3] = -0.03  # TCP 3 cm inside the table
    reachable, result, verdict, moved = _attempt(rig, grasp, width=0.06)
    _, data, ex, _ = rig
    assert not reachable
    assert not result.reached and result.blocked_in == "advance"
    assert verdict.outcome == "collision"
    # The box is 8 cm tall and the fingers 7 cm long: the gripper's finger base lands on the
    # box top (TCP 2.75 cm up) before the fingertips reach the table (TCP 1.75 cm up).
    assert result.hit == Hit("gripper", "object", NAMES.index("box"))
    assert np.all(moved < 0.005)  # the blocked fingers may brush the box, never knock it away
    assert np.linalg.norm(data.site_xpos[ex.ids.tcp_site] - ex.home_tcp[:3, 3]) < 0.003


def test_fingertips_on_object_top_is_collision(rig) -> None:
    grasp = _grasp("box")
    grasp[2, 3] = 0.09  # fingertips (1.75 cm below the TCP) land on the box top at 8 cm
    _, result, verdict, _ = _attempt(rig, grasp, width=0.03)
    assert verdict.outcome == "collision" and result.blocked_in == "advance"
    assert result.hit is not None and (result.hit.part, result.hit.thing) == ("fingertip", "object")


def test_divergence_raises_simulation_error(rig) -> None:
    model, data, ex, _ = rig
    _reset(model, data, ex)
    data.qfrc_applied[ex.ids.arm_dof_adr[0]] = 1e30  # blows up the first physics step
    with pytest.raises(SimulationError):
        ex.execute(data, _grasp("box"), width=0.06)


def test_ik_reachability(rig) -> None:
    ex = rig[2]
    far = pose_matrix(R_DOWN, np.array([1.5, 0.0, 0.10]))
    assert not ex.ik.solve(far, robot.HOME_QPOS).converged
    r = ex.ik.solve(_grasp("box"), robot.HOME_QPOS)
    assert r.converged and r.position_error < 0.002
    np.testing.assert_allclose(ex.ik.tcp_pose(r.q), _grasp("box"), atol=3e-3)
    # Below the table: the IK keeps the hand above it (clearance limit), so it cannot converge.
    low = ex.ik.solve(pose_matrix(R_DOWN, np.array([0.5, 0.0, -0.03])), robot.HOME_QPOS)
    fingertip_z = ex.ik.tcp_pose(low.q)[2, 3] - robot.PAD_LENGTH / 2
    assert not low.converged and fingertip_z > -0.001


def test_home_pose_matches_robot_model(rig) -> None:
    home = rig[2].home_tcp
    np.testing.assert_allclose(home[:3, 3], [0.435, 0.0, 0.415], atol=1e-3)
    np.testing.assert_allclose(home[:3, :3], R_DOWN, atol=1e-3)


def test_translate_then_rotate_sequence() -> None:
    start = pose_matrix(R_DOWN, np.array([0.435, 0.0, 0.415]))
    grasp = pose_matrix(R_DOWN @ _rot("z", 60) @ _rot("y", 25), np.array([0.55, -0.1, 0.05]))
    pre = pose_matrix(grasp[:3, :3], grasp[:3, 3] - 0.10 * grasp[:3, 2])
    limits = SpeedLimits()
    translate, rotate, advance = translate_then_rotate(start, pre, grasp, limits)
    assert [s.name for s in (translate, rotate, advance)] == ["translate", "rotate", "advance"]
    for t in np.linspace(0.0, translate.duration, 7):
        np.testing.assert_allclose(translate.at(t)[:3, :3], start[:3, :3], atol=1e-12)
    mid = translate.at(translate.duration / 2)[:3, 3]
    np.testing.assert_allclose(mid, (start[:3, 3] + pre[:3, 3]) / 2, atol=1e-12)  # s(1/2) = 1/2
    np.testing.assert_allclose(translate.at(translate.duration)[:3, 3], pre[:3, 3], atol=1e-12)
    for t in np.linspace(0.0, rotate.duration, 7):
        np.testing.assert_allclose(rotate.at(t)[:3, 3], pre[:3, 3], atol=1e-12)
    np.testing.assert_allclose(rotate.at(rotate.duration), pre, atol=1e-9)
    # The advance moves along the approach axis only, at the (slower) approach speed.
    for t in np.linspace(0.0, advance.duration, 5):
        T = advance.at(t)
        np.testing.assert_allclose(T[:3, :3], grasp[:3, :3], atol=1e-9)
        d = T[:3, 3] - grasp[:3, 3]
        np.testing.assert_allclose(np.cross(d, grasp[:3, 2]), 0.0, atol=1e-12)
    assert advance.duration == pytest.approx(MIN_JERK_PEAK * 0.10 / limits.approach)


def test_segment_speed_limits() -> None:
    a = pose_matrix(np.eye(3), np.zeros(3))
    b = pose_matrix(_rot("z", 90), np.array([0.3, 0.0, 0.0]))
    seg = Segment.between(a, b, linear_speed=0.5, angular_speed=1.0)
    ts = np.linspace(0.0, seg.duration, 401)
    p = np.array([seg.at(t)[:3, 3] for t in ts])
    ang = np.array([Rotation.from_matrix(seg.at(t)[:3, :3]).magnitude() for t in ts])
    dt = ts[1] - ts[0]
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    w = np.abs(np.diff(ang)) / dt
    assert v.max() <= 0.5 * 1.001 and w.max() <= 1.0 * 1.001
    assert max(v.max() / 0.5, w.max() / 1.0) > 0.99  # the binding limit is reached at mid-way


def _result(**kw) -> ExecutionResult:
    base = {"reached": True, "blocked_in": "", "in_hand_closed": (0,), "in_hand_lifted": (0,),
                "in_hand_at_bin": (0,), "final_opening": 0.05, "sim_time": 6.0}
    base.update(kw)
    return ExecutionResult(**base)


def test_judge_outcomes() -> None:
    none, zero = np.array([False, False]), np.array([True, False])
    assert judge_attempt(_result(), none, zero).outcome == "success"
    assert judge_attempt(_result(), zero, zero).outcome == "dropped"  # already in the bin before
    blocked = _result(reached=False, blocked_in="advance", failure="blocked", hit=Hit("fingertip", "table"))
    assert judge_attempt(blocked, none, none).outcome == "collision"
    # Not reached with nothing hit, or a reference the IK could not bring there: the harness's failure.
    assert judge_attempt(_result(reached=False, blocked_in="advance", failure="blocked"), none, none
                         ).outcome == "ik_failure"
    assert judge_attempt(_result(reached=False, blocked_in="advance", failure="unreached"), none, none
                         ).outcome == "ik_failure"
    assert judge_attempt(_result(in_hand_closed=(), in_hand_lifted=(), in_hand_at_bin=()),
                         none, none).outcome == "missed"
    assert judge_attempt(_result(in_hand_lifted=(), in_hand_at_bin=()), none, none).outcome == "slipped"
    assert judge_attempt(_result(in_hand_at_bin=()), none, none).outcome == "dropped"
    # Two objects picked at once, one lands in the bin: success, n_lifted = 2.
    two = _result(in_hand_closed=(0, 1), in_hand_lifted=(0, 1), in_hand_at_bin=(0, 1))
    v = judge_attempt(two, none, np.array([False, True]))
    assert v.outcome == "success" and v.target == 1 and v.n_lifted == 2 and v.placed == (1,)


def test_pads_take_the_gripped_objects_friction(rig) -> None:
    """While a pad touches an object, its sliding friction is that object's pad-object value;
    the next attempt starts from the model's pad value again (episodes stay order-free)."""
    model, data, ex, _ = rig
    pads = ex.ids.pad_geoms
    default = model.geom_friction[pads, 0].copy()
    per_object = np.linspace(0.55, 0.95, len(NAMES))
    target = NAMES.index("box")
    seen: list[np.ndarray] = []
    original = ex.gripper.update_pad_friction

    def spy(d: mujoco.MjData) -> None:
        original(d)
        if ex.gripper.objects_in_hand(d) == (target,):
            seen.append(model.geom_friction[pads, 0].copy())

    ex.gripper.set_object_pad_friction(per_object)
    ex.gripper.update_pad_friction = spy
    try:
        _, result, verdict, _ = _attempt(rig, _grasp("box"), width=0.06)
        assert verdict.outcome == "success"
        assert seen and np.allclose(np.array(seen[1:]), per_object[target])  # after the first period
        _reset(model, data, ex)
        ex.execute(data, _grasp("box") @ pose_matrix(np.eye(3), np.array([0.0, 0.0, -0.3])), 0.06)
        assert np.allclose(model.geom_friction[pads, 0], default)  # reset, then touched no object
    finally:
        ex.gripper.update_pad_friction = original
        ex.gripper.set_object_pad_friction(None)
    assert np.allclose(model.geom_friction[pads, 0], default)
