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

from simbench.world.suite import load_suite


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def bench_world(suite_name: str, track: str, scene: int, repeats: int = 20) -> str:
    from simbench.harness.episode import SceneRuntime, _State, observe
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


def bench_depth(suite_name: str, scenes: int = 7, seed: int = 0) -> str:
    """Depth realism over the suite's first scenes per track, from the initial wrist view.

    Per track: the fraction of transparent-object pixels whose noisy depth is invalid or off
    by more than 1 cm (target >= 60 %), the same for opaque (general + glossy) object pixels
    (target <= 5 %), and the RMS error on background (table) interiors against the D435
    formula z^2 * subpixel / (f * baseline) at the same mean depth (target within 2x).
    """
    from simbench.harness.episode import SceneRuntime, first_observation
    from simbench.sensing.depth_stats import depth_error_stats
    from simbench.sensing.noise_opaque import axial_rms

    suite = load_suite(suite_name)
    lines = [f"simbench bench depth — suite {suite.name}, scenes 1..{scenes}, trial 0, seed {seed}",
             f"  {'track':<12} {'material':<12} {'pixels':>9} {'invalid':>8} {'off>1cm':>8} {'bad':>7}"]
    table_rows = []
    for track in suite.tracks:
        acc: dict[str, np.ndarray] = {}
        rms_sq, rms_n, depth_sum = 0.0, 0, 0.0
        fx = 0.0
        for scene in range(1, scenes + 1):
            rt = SceneRuntime.build(suite, track, scene)
            obs, frame = first_observation(rt, 0, seed, privileged=False)
            stats = depth_error_stats(obs.depth, frame.depth, frame.segmentation, rt.scene.info.object_kinds)
            for kind, s in stats.items():
                if s["pixels"] > 0:
                    a = acc.setdefault(kind, np.zeros(3))
                    a += [s["pixels"], s["invalid_frac"] * s["pixels"], s["off_frac"] * s["pixels"]]
            bg = stats["background"]
            if np.isfinite(bg["rms_m"]):
                rms_sq += bg["rms_m"] ** 2 * bg["pixels"]
                rms_n += int(bg["pixels"])
                depth_sum += bg["mean_depth_m"] * bg["pixels"]
            fx = float(obs.K[0, 0])
            rt.close()
        groups = {"transparent": ["transparent"], "opaque": ["general", "glossy"], "glossy": ["glossy"]}
        for label, kinds in groups.items():
            a = sum((acc[k] for k in kinds if k in acc), np.zeros(3))
            if a[0] == 0:
                continue
            inv, off = a[1] / a[0], a[2] / a[0]
            lines.append(f"  {track:<12} {label:<12} {int(a[0]):>9} {inv:>8.1%} {off:>8.1%} {inv + off:>7.1%}")
        z = depth_sum / max(rms_n, 1)
        rms = float(np.sqrt(rms_sq / max(rms_n, 1)))
        from simbench.sensing.depth_noise import DepthNoiseConfig

        formula = float(axial_rms(z, fx, DepthNoiseConfig.from_dict(suite.noise).d435))
        table_rows.append(f"  {track:<12} table RMS {rms * 1e3:.2f} mm at z = {z:.3f} m; D435 formula "
                          f"{formula * 1e3:.2f} mm; ratio {rms / formula:.2f}")
    return "\n".join(lines + table_rows)


def bench_settle(suite_name: str, scenes: int = 20, seed: int = 0) -> str:
    """Drop-and-settle statistics over ``scenes`` scenes per track (trial 0).

    Per track: scenes at rest (< rest_speed) inside the workspace within the settle budget,
    the worst simulated settle time, re-drops, the deepest object penetration at rest, and
    the wall time per layout.
    """
    from simbench.world.layout import object_positions
    from simbench.world.scene import build_scene
    from simbench.world.trial import start_trial

    suite = load_suite(suite_name)
    ws = suite.workspace
    lines = [f"simbench bench settle — suite {suite.name}, scenes 1..{scenes}, trial 0, seed {seed}",
             f"  {'track':<12} {'ok':>7} {'worst sim s':>11} {'mean sim s':>10} {'re-drops':>8} "
             f"{'max pen mm':>10} {'wall ms':>8}"]
    for track in suite.tracks:
        ok, sims, redrops, pens, walls = 0, [], 0, [], []
        for scene in range(1, scenes + 1):
            sm = build_scene(suite, track, scene)
            data = mujoco.MjData(sm.model)
            t0 = time.perf_counter()
            r, _ = start_trial(sm, data, suite, 0, seed)
            walls.append(time.perf_counter() - t0)
            inside = ws.contains(object_positions(sm, data)[:, :2]).all()
            ok += int(inside and not r.outside and r.max_speed < ws.rest_speed and r.sim_time <= ws.settle_time + 1e-6
                      and r.max_penetration < 0.002)
            sims.append(r.sim_time)
            redrops += r.redrops
            pens.append(r.max_penetration)
        lines.append(f"  {track:<12} {ok:>3}/{scenes:<3} {max(sims):>11.2f} {np.mean(sims):>10.2f} {redrops:>8} "
                     f"{max(pens) * 1e3:>10.2f} {np.mean(walls) * 1e3:>8.0f}")
    return "\n".join(lines)


_NULL_SERVER = ("import sys; sys.path.insert(0, sys.argv[1]); import numpy as np, wire\n"
                "class Null:\n"
                "    def detect(self, frame):\n"
                "        return np.tile(np.r_[1.0, 0.05, 0.02, 0.02, np.eye(3).ravel(), 0, 0, 0.5, -1], (50, 1))\n"
                "wire.serve(Null)\n")


def bench_detect(suite_name: str, detectors: list[str], scenes: int = 3, repeats: int = 3,
                 threads: int = 1, seed: int = 0, sealed: bool = False) -> str:
    """Per-frame ``detect()`` time of each detector on the suite's initial wrist frames.

    Frames: scenes 1..``scenes`` of every track, trial 0 (rendered once, reused by every
    detector). Torch and BLAS run on ``threads`` threads, as one runner worker does. Per
    detector and track: median and max wall time over ``repeats`` calls per frame, and the
    mean number of grasps returned. With ``sealed``, each detector is also timed behind the
    detector protocol (``--sealed``), and the protocol's own round trip is timed with a server
    that returns 50 fixed grasps at once.
    """
    import torch

    from simbench.api.registry import get_detector
    from simbench.harness.episode import SceneRuntime, first_observation

    torch.set_num_threads(threads)
    suite = load_suite(suite_name)
    frames: dict[str, list] = {}
    for track in suite.tracks:
        for scene in range(1, scenes + 1):
            rt = SceneRuntime.build(suite, track, scene)
            obs, _ = first_observation(rt, 0, seed, privileged=True)
            frames.setdefault(track, []).append(obs)
            rt.close()
    h, w = next(iter(frames.values()))[0].depth.shape
    lines = [f"simbench bench detect — suite {suite.name}, scenes 1..{scenes} per track, {w}×{h}, "
             f"{threads} thread(s), {repeats} calls per frame",
             f"  {'detector':<18} {'track':<12} {'median s':>9} {'max s':>7} {'grasps':>7}"]
    runs = [(spec, spec) for spec in detectors]
    if sealed:
        import shlex
        import sys
        from pathlib import Path

        import simbench.protocol.wire as wire
        from simbench.protocol.remote import sealed_spec

        null = "exec:" + shlex.join([sys.executable, "-c", _NULL_SERVER, str(Path(wire.__file__).parent)])
        runs = [r for spec in detectors for r in ((spec, spec), (f"{spec} sealed", sealed_spec(spec)))]
        runs.append(("protocol only", null))
    for label, spec in runs:
        det = get_detector(spec)
        for track, obs_list in frames.items():
            times, counts = [], []
            for obs in obs_list:
                if not getattr(det, "needs_privileged", False):
                    obs = type(obs)(rgb=obs.rgb, depth=obs.depth, K=obs.K, world_T_cam=obs.world_T_cam)
                for _ in range(repeats):
                    det.reset(seed)
                    t0 = time.perf_counter()
                    counts.append(len(det.detect(obs)))
                    times.append(time.perf_counter() - t0)
            lines.append(f"  {label:<18} {track:<12} {np.median(times):>9.3f} {max(times):>7.3f} "
                         f"{np.mean(counts):>7.1f}")
        close = getattr(det, "close", None)
        if callable(close):
            close()
    return "\n".join(lines)
