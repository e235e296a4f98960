"""A box at a known pose, seen by the real wrist camera: a grasp built in the camera frame
from its pixels lands on the box through world_T_cam and the TCP conversion, and executes."""

import mujoco
import numpy as np

import simbench  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from simbench.api.grasps import GraspSet, grasp_to_tcp
from simbench.control.executor import PickPlaceExecutor
from simbench.harness.judge import in_bin, judge_attempt
from simbench.sensing.camera import RGBDCamera
from simbench.world import robot
from simbench.world.layout import reset_robot
from simbench.world.suite import BinConfig

BOX_CENTRE = np.array([0.56, -0.04, 0.04])  # on the table (z = 0), 8 cm tall
BOX_HALF = np.array([0.025, 0.03, 0.04])
BOX_YAW = np.deg2rad(20.0)


def _scene():
    spec = robot.robot_spec()
    spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.6, 0.7, 0.02],
                            pos=[0.35, 0.0, -0.02], rgba=[0.7, 0.7, 0.7, 1])
    b = BinConfig()
    hx, hy, w, h = b.inner_size[0] / 2, b.inner_size[1] / 2, b.wall_thickness, b.wall_height
    for pos, size in (([0, 0, w / 2], [hx + w, hy + w, w / 2]), ([-hx - w / 2, 0, h / 2], [w / 2, hy + w, h / 2]),
                      ([hx + w / 2, 0, h / 2], [w / 2, hy + w, h / 2]), ([0, -hy - w / 2, h / 2], [hx, w / 2, h / 2]),
                      ([0, hy + w / 2, h / 2], [hx, w / 2, h / 2])):
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=size,
                                pos=[b.center[0] + pos[0], b.center[1] + pos[1], pos[2]])
    body = spec.worldbody.add_body(name="box", pos=BOX_CENTRE.tolist(),
                                   quat=[np.cos(BOX_YAW / 2), 0, 0, np.sin(BOX_YAW / 2)])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=BOX_HALF.tolist(), mass=0.2, group=0,
                  rgba=[0.8, 0.3, 0.2, 1], friction=[0.8, 0.005, 0.0001])
    model = spec.compile()
    geom_object = np.full(model.ngeom, -1, dtype=np.int32)
    geom_object[model.geom_bodyid == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")] = 0
    return model, geom_object


def test_grasp_from_pixels_lands_on_the_box_and_picks_it():
    model, geom_object = _scene()
    data = mujoco.MjData(model)
    reset_robot(model, data)
    mujoco.mj_forward(model, data)
    with RGBDCamera(model, geom_object, camera=robot.WRIST_CAMERA) as cam:
        frame = cam.render(data)
    K_inv = np.linalg.inv(frame.K)
    # The box's pixels and their camera-frame points, from the rendered depth only.
    v, u = np.nonzero(frame.segmentation == 0)
    pts = frame.depth[v, u, None] * (K_inv @ np.stack([u, v, np.ones_like(u)]).astype(float)).T
    world = pts @ frame.world_T_cam[:3, :3].T + frame.world_T_cam[:3, 3]
    # Every back-projected box pixel lies on the true box surface (top face or sides).
    local = (world - BOX_CENTRE) @ np.array([[np.cos(BOX_YAW), -np.sin(BOX_YAW), 0],
                                            [np.sin(BOX_YAW), np.cos(BOX_YAW), 0], [0, 0, 1]])
    assert np.all(np.abs(local) <= BOX_HALF + 0.003)
    top = pts[np.abs(world[:, 2] - 2 * BOX_HALF[2]) < 0.002]
    assert len(top) > 500
    centre_cam = top.mean(axis=0)
    # Camera-frame grasp: approach along the camera's optical axis (straight down), closing
    # along the box's short (local x) axis seen in the camera frame.
    x_world = np.array([np.cos(BOX_YAW), np.sin(BOX_YAW), 0.0])
    approach = np.array([0.0, 0.0, 1.0])
    closing = frame.cam_T_world[:3, :3] @ x_world
    closing -= closing.dot(approach) * approach
    closing /= np.linalg.norm(closing)
    R = np.stack([approach, closing, np.cross(approach, closing)], axis=1)
    depth = 0.03  # fingertips 3 cm below the top face
    grasps = GraspSet.from_components(scores=[1.0], widths=[0.06], R=R[None], t=centre_cam[None],
                                      depths=[depth]).validate()
    g_world = grasps.to_world(frame.world_T_cam)[0]
    tcp = grasp_to_tcp(g_world, depth, robot.PAD_LENGTH)
    # The TCP sits on the box axis, (depth - pad/2) below the top face; fingers close across x.
    expected = BOX_CENTRE + np.array([0, 0, BOX_HALF[2] - (depth - robot.PAD_LENGTH / 2)])
    assert np.linalg.norm(tcp[:3, 3] - expected) < 0.003
    assert abs(abs(tcp[:3, 1] @ x_world) - 1) < 1e-3 and tcp[:3, 2] @ [0, 0, -1] > 0.999
    # And the real arm picks it through physics.
    ex = PickPlaceExecutor(model, geom_object, bin_center=BinConfig().center,
                           bin_rim_height=BinConfig().wall_height)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "box")
    before = in_bin(data.xpos[[body]], BinConfig())
    result = ex.execute(data, tcp, 0.06)
    verdict = judge_attempt(result, before, in_bin(data.xpos[[body]], BinConfig()))
    assert verdict.outcome == "success"
