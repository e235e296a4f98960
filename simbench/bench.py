"""``simbench bench``: measured performance numbers quoted in issue notes.

``bench world`` reports, for one scene: object generation + model compile time, the physics
step time of the settled scene (robot holding its pose, objects at rest), the drop-and-settle
time of one trial, and the wrist RGB-D render time at the suite's resolution (RGB, depth,
background depth and segmentation passes together), plus the depth-noise time.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from simbench.config import load_suite


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_world(suite_name: str, track: str, scene: int, repeats: int = 20) -> str:
    from simbench.episode import SceneRuntime, _State, observe
    from simbench.world.scene import build_scene, scene_assets
    from simbench.world.trial import start_trial

    suite = load_suite(suite_name)
    t0 = time.perf_counter()
    assets = scene_assets(suite, track, scene)
    t_assets = time.perf_counter() - t0
    t0 = time.perf_counter()
    build_scene(suite, track, scene)
    t_build = time.perf_counter() - t0
    rt = SceneRuntime.build(suite, track, scene)
    t0 = time.perf_counter()
    layout, seeds = start_trial(rt.scene, rt.data, suite, 0, 0)
    t_settle = time.perf_counter() - t0
    model, data = rt.scene.model, rt.data
    n_steps = 500
    t_step = _median_time(lambda: mujoco.mj_step(model, data, nstep=n_steps), max(3, repeats // 4)) / n_steps
    state = _State(active=np.ones(len(assets), dtype=bool))
    rng = np.random.default_rng(0)
    t_render = _median_time(lambda: rt.camera.render(data), repeats)
    frame = rt.camera.render(data)
    t_noise = _median_time(lambda: rt.noise.apply(frame, rt.scene.info.object_kinds, rng), repeats)
    t_obs = _median_time(lambda: observe(rt, rng, state, privileged=False), max(3, repeats // 2))
    rt.close()
    w, h = suite.camera.width, suite.camera.height
    lines = [
        f"simbench bench world — suite {suite.name}, track {track}, scene {scene} ({len(assets)} objects)",
        f"  object generation           {t_assets * 1e3:9.1f} ms",
        f"  scene build (incl. compile) {t_build * 1e3:9.1f} ms  (nbody={model.nbody}, ngeom={model.ngeom})",
        f"  physics step (settled)      {t_step * 1e3:9.3f} ms  (timestep {model.opt.timestep * 1e3:.1f} ms, "
        f"real-time factor {model.opt.timestep / t_step:.1f}x, ncon={data.ncon})",
        f"  drop + settle one trial     {t_settle * 1e3:9.1f} ms  ({layout.sim_time:.2f} s simulated, "
        f"{layout.redrops} re-drops)",
        f"  RGB-D render {w}x{h}       {t_render * 1e3:9.1f} ms  (rgb + depth + background depth + segmentation)",
        f"  depth noise                 {t_noise * 1e3:9.1f} ms",
        f"  full observation            {t_obs * 1e3:9.1f} ms  (render + noise)",
    ]
    return "\n".join(lines)
