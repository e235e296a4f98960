"""One clear-the-table episode (docs/evaluation.md): observe → detect → select → execute → judge.

:class:`SceneRuntime` holds what is built once per scene (model, physics state, camera,
noise model, IK/executor); :func:`run_episode` plays one trial of it with a detector and
returns plain records. The loop per attempt:

1. render the wrist RGB-D frame and apply the depth-noise model (seeded by the trial);
2. call the detector; an exception or invalid grasps is a ``detector_error`` attempt;
3. candidates in score order: convert to the TCP pose (choosing, of the two symmetric
   2-finger poses, the one needing less wrist rotation) and keep the first whose pre-grasp
   and grasp poses kinematic IK reaches — else ``unreachable``;
4. execute through physics, judge, then take placed, pushed-in and knocked-out objects out
   of play. An object in the bin counts as *placed* only when this attempt held it; one that
   got there otherwise is *pushed in*; one off the table or out of the workspace is *lost*.

The episode ends when no object is left in play — ``cleared`` when every object was placed,
``emptied`` when some were pushed in or lost — after ``max_attempts``, after
``consecutive_failures`` failures in a row (when set), when the detector has no usable grasp
(``no_grasp``, also after ``unreachable``: a deterministic detector would repeat itself), or
when physics diverges (``sim_error``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from simbench.api.detector import Detector, Observation, Privileged
from simbench.api.grasps import GraspSet, flip_about_approach, grasp_to_tcp, pose_matrix
from simbench.api.records import AttemptRecord, EpisodeRecord, is_counted
from simbench.control.executor import ExecutorConfig, PickPlaceExecutor, SimulationError
from simbench.control.ik import IKResult
from simbench.harness.detector_call import call_detector
from simbench.harness.judge import in_bin, judge_attempt, out_of_workspace
from simbench.harness.thumbnail import attempt_thumbnail
from simbench.sensing.camera import RGBDCamera, RGBDFrame
from simbench.sensing.depth_noise import DepthNoise
from simbench.world import robot
from simbench.world.materials import pad_friction
from simbench.world.scene import SceneModel, build_scene
from simbench.world.suite import Suite
from simbench.world.trial import start_trial

MAX_CANDIDATES = 20  # reachability-checked grasps per attempt, in score order


@dataclass
class SceneRuntime:
    """Everything built once per scene and reused by its trials."""

    suite: Suite
    scene: SceneModel
    data: mujoco.MjData
    camera: RGBDCamera
    noise: DepthNoise
    executor: PickPlaceExecutor

    @classmethod
    def build(cls, suite: Suite, track: str, scene: int) -> SceneRuntime:
        sm = build_scene(suite, track, scene)
        data = mujoco.MjData(sm.model)
        camera = RGBDCamera(sm.model, sm.info.geom_object, camera=robot.WRIST_CAMERA,
                            width=suite.camera.width, height=suite.camera.height)
        p = suite.protocol
        executor = PickPlaceExecutor(
            sm.model, sm.info.geom_object, bin_center=suite.bin.center,
            bin_rim_height=sm.info.table_height + suite.bin.wall_height,
            table_height=sm.info.table_height,
            config=ExecutorConfig(pregrasp_distance=p.pregrasp_distance, lift_height=p.lift_height),
            pad_friction=np.array([pad_friction(a.material) for a in sm.assets]))
        return cls(suite=suite, scene=sm, data=data, camera=camera, noise=DepthNoise(suite.noise),
                   executor=executor)

    def close(self) -> None:
        self.camera.close()


@dataclass
class _State:
    """Which objects are still in play during an episode."""

    active: np.ndarray  # (N,) bool: on the table in the workspace
    placed: int = 0  # put in the bin by a grasp
    pushed_in: int = 0  # reached the bin without being grasped
    lost: int = 0


def _park(rt: SceneRuntime, index: int) -> None:
    """Take object ``index`` out of play: rest it on the floor behind the robot."""
    info, d = rt.scene.info, rt.data
    adr, dof = info.qpos_adr[index], info.dof_adr[index]
    zmin = float(rt.scene.assets[index].visual.vertices[:, 2].min())
    p = info.park_position(index)
    d.qpos[adr:adr + 3] = [p[0], p[1], -rt.suite.table.legs_height - zmin + 0.002]
    d.qpos[adr + 3:adr + 7] = [1.0, 0.0, 0.0, 0.0]
    d.qvel[dof:dof + 6] = 0.0


def _positions(rt: SceneRuntime) -> np.ndarray:
    return rt.data.xpos[rt.scene.info.body_ids].copy()


def observe(rt: SceneRuntime, rng: np.random.Generator, state: _State,
            privileged: bool) -> tuple[Observation, RGBDFrame]:
    """Render the wrist frame, add sensor noise, package it for the detector."""
    mujoco.mj_forward(rt.scene.model, rt.data)
    frame = rt.camera.render(rt.data)
    depth = rt.noise.apply(frame, rt.scene.info.object_kinds, rng)
    priv = None
    if privileged:
        info = rt.scene.info
        ids = np.flatnonzero(state.active)
        poses = np.stack([pose_matrix(rt.data.xmat[info.body_ids[i]].reshape(3, 3), rt.data.xpos[info.body_ids[i]])
                          for i in ids]) if len(ids) else np.zeros((0, 4, 4))
        priv = Privileged(
            clean_depth=frame.depth, segmentation=frame.segmentation, object_ids=ids.astype(np.int64),
            object_names=tuple(info.objects[i].name for i in ids), object_poses=poses,
            object_meshes=tuple((rt.scene.assets[i].visual.vertices.copy(), rt.scene.assets[i].visual.faces.copy())
                                for i in ids),
            object_kinds=tuple(info.objects[i].material for i in ids), table_height=info.table_height)
    obs = Observation(rgb=frame.rgb, depth=depth.astype(np.float32), K=frame.K,
                      world_T_cam=frame.world_T_cam, privileged=priv)
    return obs, frame


def first_observation(rt: SceneRuntime, trial: int, seed: int,
                      privileged: bool) -> tuple[Observation, RGBDFrame]:
    """Start ``trial`` of a built scene (seeded drop and settle) and render its first wrist frame.

    What a detector sees first in that episode of ``simbench run`` (same seeds, same noise),
    for benchmarks, exports and tests that need one real frame.
    """
    _, seeds = start_trial(rt.scene, rt.data, rt.suite, trial, seed)
    state = _State(active=np.ones(len(rt.scene.info.objects), dtype=bool))
    return observe(rt, np.random.default_rng(seeds.noise), state, privileged=privileged)


def scene_frame(suite: Suite, track: str, scene: int, trial: int = 0, seed: int = 0,
                privileged: bool = True) -> Observation:
    """:func:`first_observation` of one episode of a scene built (and closed) here."""
    rt = SceneRuntime.build(suite, track, scene)
    try:
        obs, _ = first_observation(rt, trial=trial, seed=seed, privileged=privileged)
    finally:
        rt.close()
    return obs


def aimed_object(rt: SceneRuntime, point: np.ndarray, active: np.ndarray) -> tuple[int, float, float]:
    """The active object whose collision geometry is nearest to ``point`` (world), or -1;
    that distance (m) and the object's top (world z; NaN without an object).

    Distance to each collision geom's oriented bounding box (``geom_aabb`` in the geom frame):
    ``|max(|R^T (p - x) - c| - h, 0)|``; 0 inside. The box's top is
    ``x_z + R_z·c + |R_z|·h`` (``R_z`` the third row of the geom's rotation). The grasp's
    target for outcome bookkeeping and the attempt's grasp geometry.
    """
    m, d = rt.scene.model, rt.data
    owner = np.asarray(rt.scene.info.geom_object)
    geoms = np.flatnonzero((owner >= 0) & active[np.clip(owner, 0, None)])
    if len(geoms) == 0:
        return -1, math.nan, math.nan
    rel = point[None, :] - d.geom_xpos[geoms]
    R = d.geom_xmat[geoms].reshape(-1, 3, 3)
    local = np.einsum("nji,nj->ni", R, rel)
    box = m.geom_aabb[geoms]
    dist = np.linalg.norm(np.maximum(np.abs(local - box[:, :3]) - box[:, 3:], 0.0), axis=1)
    best = int(np.argmin(dist))
    target = int(owner[geoms[best]])
    mine = owner[geoms] == target
    top = (d.geom_xpos[geoms, 2] + np.einsum("nj,nj->n", R[:, 2], box[:, :3])
           + np.einsum("nj,nj->n", np.abs(R[:, 2]), box[:, 3:]))
    return target, float(dist[best]), float(top[mine].max())


def _wrist_turn(tcp: np.ndarray, home: np.ndarray) -> float:
    """Angle (rad) between the TCP closing axes of a pose and the home pose."""
    return float(np.arccos(np.clip(np.dot(tcp[:3, 1], home[:3, 1]), -1.0, 1.0)))


def select_grasp(rt: SceneRuntime, grasps: GraspSet, world_T_cam: np.ndarray
                 ) -> tuple[int, np.ndarray, IKResult] | None:
    """Highest-scoring grasp the arm reaches: (row, TCP pose in world, IK at the grasp)."""
    ex = rt.executor
    order = np.argsort(-grasps.scores, kind="stable")[:MAX_CANDIDATES]
    poses = grasps.to_world(world_T_cam)
    for row in order:
        g = poses[row]
        options = [g, flip_about_approach(g)]
        tcps = [grasp_to_tcp(o, grasps.depths[row], robot.PAD_LENGTH) for o in options]
        tcps.sort(key=lambda T: _wrist_turn(T, ex.home_tcp))
        for tcp in tcps:
            pre = pose_matrix(tcp[:3, :3], tcp[:3, 3] - ex.config.pregrasp_distance * tcp[:3, 2])
            r_pre = ex.ik.solve(pre, robot.HOME_QPOS)
            if not r_pre.converged:
                continue
            r_grasp = ex.ik.solve(tcp, r_pre.q)
            if r_grasp.converged:
                return int(row), tcp, r_grasp
    return None


def run_episode(rt: SceneRuntime, detector: Detector, trial: int, seed: int,
                detect_timeout: float | None = None,
                thumbnails: list[tuple[int, bytes]] | None = None) -> tuple[EpisodeRecord, list[AttemptRecord]]:
    """Play one trial of the scene with ``detector``; physics state is reset first.

    ``detect_timeout`` (s) bounds each ``detect`` call; a call past it is a ``detector_error``.
    ``thumbnails``: when given, gets (attempt, JPEG) per attempt: the frame the detector saw
    and the grasp executed (:mod:`simbench.harness.thumbnail`).
    """

    def thumbnail(obs: Observation, outcome: str, tcp: np.ndarray | None = None, width: float = 0.0) -> None:
        if thumbnails is not None:
            thumbnails.append((attempt, attempt_thumbnail(obs.rgb, obs.depth, obs.K, obs.world_T_cam, outcome,
                                                          tcp, width)))

    t_episode = time.perf_counter()
    suite, info = rt.suite, rt.scene.info
    _, seeds = start_trial(rt.scene, rt.data, suite, trial, seed)
    noise_rng = np.random.default_rng(seeds.noise)
    if hasattr(detector, "reset"):
        detector.reset(seeds.detector)
    n = len(info.objects)
    state = _State(active=np.ones(n, dtype=bool))
    max_attempts = max(1, int(math.ceil(suite.protocol.max_attempts_factor * n)))
    limit_fail = suite.protocol.consecutive_failures
    records: list[AttemptRecord] = []
    counted, successes, fails_in_row, end_reason = 0, 0, 0, "max_attempts"
    ws = suite.workspace
    name = getattr(detector, "name", type(detector).__name__)
    attempt = 0
    while True:
        if not state.active.any():
            break
        if counted >= max_attempts:
            end_reason = "max_attempts"
            break
        attempt += 1
        rt.executor.timings.physics_s = rt.executor.timings.ik_s = 0.0
        t0 = time.perf_counter()
        obs, _frame = observe(rt, noise_rng, state, getattr(detector, "needs_privileged", False))
        render_s = time.perf_counter() - t0
        base = dict(track=info.track, scene=info.scene, trial=trial, attempt=attempt, detector=name,
                    render_s=render_s)
        t0 = time.perf_counter()
        call = call_detector(detector, obs, detect_timeout)
        grasps, error = call.grasps, call.error
        detect_s = time.perf_counter() - t0
        if error:
            records.append(AttemptRecord(**base, object="", outcome="detector_error", success=False,
                                         detect_s=detect_s))
            thumbnail(obs, "detector_error")
            counted += 1
            fails_in_row += 1
            if limit_fail and fails_in_row >= limit_fail:
                end_reason = "consecutive_failures"
                break
            continue
        if len(grasps) == 0:
            records.append(AttemptRecord(**base, object="", outcome="no_grasp", success=False, detect_s=detect_s))
            thumbnail(obs, "no_grasp")
            end_reason = "no_grasp"
            break
        t0 = time.perf_counter()
        chosen = select_grasp(rt, grasps, obs.world_T_cam)
        ik_check_s = time.perf_counter() - t0
        if chosen is None:
            records.append(AttemptRecord(**base, object="", outcome="unreachable", success=False,
                                         n_grasps=len(grasps), detect_s=detect_s, ik_s=ik_check_s))
            thumbnail(obs, "unreachable")
            counted += 1
            end_reason = "no_grasp"
            break
        row, tcp, _ik = chosen
        aimed, aim_dist, target_top = aimed_object(rt, tcp[:3, 3], state.active)
        aim = dict(target=info.objects[aimed].name if aimed >= 0 else "",
                   material=info.objects[aimed].material if aimed >= 0 else "",
                   tilt_deg=float(np.degrees(np.arccos(np.clip(-tcp[2, 2], -1.0, 1.0)))),
                   grasp_depth=float(grasps.depths[row]), aim_dist_mm=1e3 * aim_dist,
                   below_top_mm=1e3 * (target_top - tcp[2, 3]))
        was_in_bin = in_bin(_positions(rt), suite.bin, info.table_height)
        t0 = time.perf_counter()
        try:
            result = rt.executor.execute(rt.data, tcp, float(grasps.widths[row]))
        except SimulationError:
            records.append(AttemptRecord(**base, **aim, object="", outcome="sim_error", success=False,
                                         score=float(grasps.scores[row]), width=float(grasps.widths[row]),
                                         n_grasps=len(grasps), detect_s=detect_s,
                                         exec_s=time.perf_counter() - t0))
            thumbnail(obs, "sim_error", tcp, float(grasps.widths[row]))
            end_reason = "sim_error"
            break
        exec_s = time.perf_counter() - t0
        pos = _positions(rt)
        now_in_bin = in_bin(pos, suite.bin, info.table_height) & (state.active | was_in_bin)
        verdict = judge_attempt(result, was_in_bin, now_in_bin)
        # Bookkeeping: objects in the bin leave it (a person empties it) — placed when this
        # attempt held them, pushed in otherwise; knocked-out ones are lost.
        held = set(result.in_hand_closed) | set(result.in_hand_lifted) | set(result.in_hand_at_bin)
        for i in verdict.placed:
            if state.active[i]:
                state.active[i] = False
                if i in held:
                    state.placed += 1
                else:
                    state.pushed_in += 1
            _park(rt, i)
        knocked = out_of_workspace(pos, ws, table_height=info.table_height) & state.active
        for i in np.flatnonzero(knocked):
            state.active[i] = False
            state.lost += 1
            _park(rt, int(i))
        mujoco.mj_forward(rt.scene.model, rt.data)
        success = verdict.outcome == "success"
        hit = result.hit if verdict.outcome == "collision" else None
        hit_thing = ""
        if hit is not None:
            hit_thing = ("target" if hit.object == aimed else "object") if hit.thing == "object" else hit.thing
        records.append(AttemptRecord(
            **base, **aim, hit_part=hit.part if hit else "", hit_thing=hit_thing,
            object=info.objects[verdict.target].name if verdict.target >= 0 else "",
            outcome=verdict.outcome, success=success, score=float(grasps.scores[row]),
            width=float(grasps.widths[row]), n_grasps=len(grasps), n_objects_lifted=verdict.n_lifted,
            closed_width=float(result.final_opening),
            detect_s=detect_s, exec_s=exec_s, physics_s=rt.executor.timings.physics_s,
            ik_s=rt.executor.timings.ik_s + ik_check_s))
        thumbnail(obs, verdict.outcome, tcp, float(grasps.widths[row]))
        counted += int(is_counted(verdict.outcome))
        successes += int(success)
        fails_in_row = 0 if success else fails_in_row + 1
        if limit_fail and fails_in_row >= limit_fail:
            end_reason = "consecutive_failures"
            break
    cleared = state.placed == n
    if not state.active.any():
        end_reason = "cleared" if cleared else "emptied"
    episode = EpisodeRecord(track=info.track, scene=info.scene, trial=trial, seed=seed, n_objects=n,
                            attempts=counted, successes=successes, cleared=cleared, lost=state.lost,
                            end_reason=end_reason, wall_s=time.perf_counter() - t_episode,
                            placed=state.placed, pushed_in=state.pushed_in)
    return episode, records
