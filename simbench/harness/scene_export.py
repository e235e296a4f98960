"""``simbench scene``: write one trial's wrist frame and model files for inspection.

Files: ``rgb.png``; ``depth.png`` (noisy depth as 16-bit millimetres, 0 =
invalid — the RealSense/GraspNet/TransCG convention); ``depth.npy`` (noisy float32 metres,
exactly what a detector gets); ``scene.xml`` and ``scene.mjb`` (the compiled model, meshes
embedded); ``qpos.npy`` (the settled state at capture). Also ``depth_clean.npy``,
``segmentation.png`` (object index + 1, 0 = none), ``overview.png`` (an outside view) and
``camera.json`` (intrinsics and world_T_cam), which make a frame reproducible outside simbench.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import mujoco
import numpy as np

from simbench.harness.episode import SceneRuntime, first_observation
from simbench.world.suite import load_suite


def render_overview(model: mujoco.MjModel, data: mujoco.MjData, width: int = 640, height: int = 480) -> np.ndarray:
    """An outside view of the robot, table and bin (free camera), RGB uint8."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [0.45, 0.15, 0.05]
    cam.distance, cam.azimuth, cam.elevation = 1.5, 200.0, -35.0
    with mujoco.Renderer(model, height, width) as r:
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = [1, 1, 1, 0, 0, 0]
        r.update_scene(data, cam, scene_option=opt)
        return r.render()


def export_scene(suite_name: str, track: str, scene: int, trial: int, seed: int, out: Path) -> list[Path]:
    suite = load_suite(suite_name)
    suite.track(track)
    out.mkdir(parents=True, exist_ok=True)
    rt = SceneRuntime.build(suite, track, scene)
    try:
        obs, frame = first_observation(rt, trial, seed, privileged=False)
        files = {
            "rgb.png": lambda p: cv2.imwrite(str(p), cv2.cvtColor(obs.rgb, cv2.COLOR_RGB2BGR)),
            "depth.png": lambda p: cv2.imwrite(str(p), np.clip(np.round(obs.depth * 1000), 0, 65535).astype(np.uint16)),
            "depth.npy": lambda p: np.save(p, obs.depth),
            "depth_clean.npy": lambda p: np.save(p, frame.depth.astype(np.float32)),
            "segmentation.png": lambda p: cv2.imwrite(str(p), (frame.segmentation + 1).astype(np.uint16)),
            "qpos.npy": lambda p: np.save(p, rt.data.qpos.copy()),
            "scene.xml": lambda p: p.write_text(rt.scene.spec.to_xml()),
            "scene.mjb": lambda p: mujoco.mj_saveModel(rt.scene.model, str(p), None),
            "overview.png": lambda p: cv2.imwrite(str(p), cv2.cvtColor(render_overview(rt.scene.model, rt.data),
                                                                       cv2.COLOR_RGB2BGR)),
            "camera.json": lambda p: p.write_text(json.dumps({
                "K": obs.K.tolist(), "world_T_cam": obs.world_T_cam.tolist(), "convention": "OpenCV",
                "width": obs.width, "height": obs.height,
                "objects": [{"name": o.name, "family": o.family, "material": o.material} for o in rt.scene.info.objects],
            }, indent=2)),
        }
        written = []
        for name, write in files.items():
            write(out / name)
            written.append(out / name)
        return written
    finally:
        rt.close()
