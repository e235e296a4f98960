"""Depth-noise models (simbench.sensing.depth_noise and friends): determinism, configuration,
and measured statistics against the D435 figures of docs/robot.md on the rendered test scene of test_sensing.py."""
from __future__ import annotations

import cv2
import numpy as np
import pytest
from test_sensing import CAM_POS, KINDS, OBJECTS, build_scene

from simbench.geometry.pointcloud import transform_points
from simbench.sensing import (
    D435Params,
    DepthNoise,
    DepthNoiseConfig,
    RGBDCamera,
    SpecularParams,
    TransparentParams,
    axial_rms,
    depth_error_stats,
)
from simbench.sensing.depth_stats import interior_mask
from simbench.sensing.noise_opaque import apply_d435, stereo_shadow_mask
from simbench.sensing.noise_transparent import transparent_depth


@pytest.fixture(scope="module")
def frame():
    model, data, geom_object = build_scene()
    with RGBDCamera(model, geom_object, width=640, height=480) as cam:
        return cam.render(data)


@pytest.fixture(scope="module")
def noisy(frame):
    """Noisy depth for three seeds with the default (realistic) configuration."""
    noise = DepthNoise()
    return [noise.apply(frame, KINDS, np.random.default_rng(s)) for s in range(3)]


def test_same_rng_state_same_output(frame, noisy):
    again = DepthNoise().apply(frame, KINDS, np.random.default_rng(0))
    assert again.dtype == np.float32 and again.shape == frame.depth.shape
    assert np.array_equal(again, noisy[0])
    assert not np.array_equal(noisy[0], noisy[1])


def test_none_model_returns_clean_depth(frame):
    out = DepthNoise(DepthNoiseConfig.uniform("none")).apply(frame, KINDS, np.random.default_rng(0))
    assert np.array_equal(out, frame.depth)


def _bad_fraction(noisy, frame, obj):
    m = frame.segmentation == obj
    clean, got = frame.depth[m], noisy[m]
    return float(np.mean((got <= 0) | (np.abs(got - clean) > 0.01)))


def test_transparent_pixels_are_mostly_wrong_or_missing(frame, noisy):
    fracs = [_bad_fraction(n, frame, OBJECTS["glass"]) for n in noisy]
    assert min(fracs) >= 0.60, fracs
    stats = depth_error_stats(noisy[0], frame.depth, frame.segmentation, KINDS)
    assert stats["transparent"]["bad_frac"] == pytest.approx(fracs[0])


def test_opaque_objects_are_mostly_right(frame, noisy):
    for obj in (OBJECTS["box"],):
        fracs = [_bad_fraction(n, frame, obj) for n in noisy]
        assert max(fracs) <= 0.05, fracs
    stats = depth_error_stats(noisy[0], frame.depth, frame.segmentation, KINDS)
    assert stats["general"]["bad_frac"] <= 0.05


def test_flat_table_rms_follows_the_d435_formula(frame, noisy):
    table = interior_mask(frame.depth, frame.segmentation, 3) & (frame.segmentation == -1)
    expected = float(axial_rms(CAM_POS[2], frame.intrinsics.fx, D435Params()))
    for n in noisy:
        ok = table & (n > 0)
        rms = float(np.sqrt(np.mean((n[ok] - frame.depth[ok]) ** 2)))
        assert expected / 2 <= rms <= expected * 2, (rms, expected)
    stats = depth_error_stats(noisy[0], frame.depth, frame.segmentation, KINDS)
    assert expected / 2 <= stats["background"]["rms_m"] <= 2 * expected


def test_rms_scales_with_depth_squared():
    K_fx, p = 400.0, D435Params(noise_corr_px=0.0, flying_fraction=0.0, dropout_fraction=0.0)
    rms = []
    for z in (0.4, 0.8):
        depth = np.full((120, 160), z, np.float32)
        out = apply_d435(depth, K_fx, p, np.random.default_rng(0))
        rms.append(float(np.sqrt(np.mean((out[out > 0] - z) ** 2))))
    assert rms[1] / rms[0] == pytest.approx(4.0, rel=0.15)
    assert rms[1] == pytest.approx(float(axial_rms(0.8, K_fx, p)), rel=0.15)


def test_specular_holes_at_the_sphere_point_facing_the_camera(frame, noisy):
    ball_c, r = np.array([0.0, -0.09, 0.03]), 0.03
    c_cam = transform_points(frame.cam_T_world, ball_c)
    facing = c_cam - r * c_cam / np.linalg.norm(c_cam)  # normal along −ray
    u, v = np.round(frame.intrinsics.project(facing)).astype(int)
    for n in noisy:
        assert np.all(n[v - 1:v + 2, u - 1:u + 2] == 0)
    ball = frame.segmentation == OBJECTS["ball"]
    holes = np.mean([np.mean(n[ball] == 0) for n in noisy])
    assert 0.01 < holes < 0.3  # a highlight spot, not the whole sphere
    # The tilted (35°) glossy plate: no highlight holes on its top face. The mask is eroded
    # by 7 px: the plate's 8 mm end face and its crease with the top face lie inside the
    # silhouette, and the crease's (averaged) normal does face the camera.
    plate = cv2.erode((frame.segmentation == OBJECTS["plate"]).astype(np.uint8),
                      np.ones((15, 15), np.uint8)).astype(bool)
    assert plate.sum() > 500
    for n in noisy:
        assert np.mean(n[plate] == 0) < 0.01


def test_specular_model_off_means_no_highlight_holes(frame):
    cfg = DepthNoiseConfig.from_dict({"models": {"glossy": "d435"}})
    out = DepthNoise(cfg).apply(frame, KINDS, np.random.default_rng(0))
    ball = frame.segmentation == OBJECTS["ball"]
    assert np.mean(out[ball] == 0) < 0.01


def test_stereo_shadow_left_of_the_box_has_the_predicted_width(frame):
    fx, b = frame.intrinsics.fx, 0.05
    shadow = stereo_shadow_mask(frame.depth, fx, b)
    box = frame.segmentation == OBJECTS["box"]
    rows = np.flatnonzero(box.any(axis=1))
    v = int(rows[len(rows) // 2])
    left_edge = int(np.flatnonzero(box[v])[0])
    width = int(shadow[v, :left_edge].sum())
    expected = fx * b * (1 / (CAM_POS[2] - 0.06) - 1 / CAM_POS[2])  # ≈ 5.9 px
    assert abs(width - expected) <= 1.0
    assert np.all(shadow[v, left_edge - width:left_edge])  # one band, adjacent to the edge
    right_edge = int(np.flatnonzero(box[v])[-1])
    assert not shadow[v, left_edge:right_edge + 15].any()  # none on the box or right of it


def test_flying_pixels_only_at_edges_and_only_when_enabled(frame):
    clean = frame.depth
    box_edge = np.abs(np.diff(clean, axis=1, prepend=clean[:, :1])) > 0.03
    mixed = lambda out: (out > 0) & (out > 0.44 + 0.01) & (out < 0.5 - 0.01)  # between box and table
    rng = np.random.default_rng(0)
    p_on = D435Params(stereo_shadows=False)
    on = apply_d435(clean, frame.intrinsics.fx, p_on, rng)
    off = apply_d435(clean, frame.intrinsics.fx, D435Params(stereo_shadows=False, flying_fraction=0.0),
                     np.random.default_rng(0))
    box = frame.segmentation == OBJECTS["box"]
    near_box = box | np.roll(box, 1, axis=1) | np.roll(box, -1, axis=1)
    near_box |= np.roll(near_box, 1, axis=0) | np.roll(near_box, -1, axis=0)
    top_or_table = (np.abs(clean - 0.44) < 1e-3) | (np.abs(clean - 0.5) < 1e-3)
    assert mixed(on)[near_box & top_or_table].sum() > 20
    assert mixed(off)[near_box & top_or_table].sum() == 0
    assert box_edge.any()


def test_min_range_and_quantisation():
    fx = 400.0
    p = D435Params(subpixel_px=0.0, flying_fraction=0.0, dropout_fraction=0.0)
    near = apply_d435(np.full((20, 30), 0.15, np.float32), fx, p, np.random.default_rng(0))
    assert np.all(near == 0)
    z = np.linspace(0.3, 1.0, 30 * 20, dtype=np.float32).reshape(20, 30)
    out = apply_d435(z, fx, p, np.random.default_rng(0))
    fb = fx * p.baseline_m
    bound = z.astype(float) ** 2 * p.disparity_step_px / (2 * fb) * 1.01 + p.depth_unit_m / 2 + 1e-6
    assert np.all(np.abs(out - z) <= bound)
    assert np.allclose(out / p.depth_unit_m, np.round(out / p.depth_unit_m), atol=1e-3)


def test_transparent_shares_edges_and_coherent_blobs(frame):
    p = TransparentParams()
    glass = OBJECTS["glass"]
    m = frame.segmentation == glass
    out, holes = transparent_depth(frame.depth, frame.depth_background, frame.segmentation,
                                   [glass], frame.rgb, p, np.random.default_rng(3))
    assert np.array_equal(out[~m], frame.depth[~m]) and not holes[~m].any()
    surface = m & ~holes & (np.abs(out - frame.depth) < 0.02) & (np.abs(out - frame.depth_background) > 0.02)
    assert np.mean(holes[m]) == pytest.approx(p.hole_fraction, abs=0.03)
    assert np.mean(surface[m]) == pytest.approx(p.surface_fraction, abs=0.05)
    # Surface pixels favour the silhouette.
    dist = cv2.distanceTransform(np.pad(m, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
    assert dist[surface].mean() < dist[m & ~surface].mean()
    # Spatially coherent: 4-neighbours inside the object mostly share their outcome.
    cls = np.where(holes, 0, np.where(surface, 1, 2))
    pair = m[:, 1:] & m[:, :-1]
    same = np.mean((cls[:, 1:] == cls[:, :-1])[pair])
    assert same > 0.8


def test_config_from_dict_is_strict_and_roundtrips():
    cfg = DepthNoiseConfig.from_dict({
        "models": {"all": "d435", "transparent": "transparent"},
        "d435": {"subpixel_px": 0.1, "baseline_m": 0.05},
        "transparent": {"blob_sigmas_px": [2, 8], "hole_fraction": 0.5, "background_fraction": 0.3},
        "specular": {"highlight_angle_deg": 12},
    })
    assert cfg.models == {"general": "d435", "glossy": "d435", "transparent": "transparent",
                          "background": "d435"}
    assert cfg.d435.subpixel_px == 0.1 and cfg.transparent.blob_sigmas_px == (2, 8)
    assert cfg.specular.highlight_angle_deg == 12.0
    assert DepthNoiseConfig.from_dict(cfg.to_dict()) == cfg
    assert DepthNoiseConfig.from_dict(None) == DepthNoiseConfig()
    with pytest.raises(ValueError, match="unknown parameter.*subpixel"):
        D435Params.from_dict({"subpixel": 0.08})
    with pytest.raises(ValueError, match="expected true or false"):
        D435Params.from_dict({"stereo_shadows": 1})
    with pytest.raises(ValueError, match="expected a number"):
        D435Params.from_dict({"subpixel_px": "0.08"})
    with pytest.raises(ValueError, match="sum to 1"):
        TransparentParams.from_dict({"hole_fraction": 0.9})
    with pytest.raises(ValueError, match="unknown table"):
        DepthNoiseConfig.from_dict({"d435x": {}})
    with pytest.raises(ValueError, match="unknown model"):
        DepthNoiseConfig.from_dict({"models": {"general": "kinect"}})
    with pytest.raises(ValueError, match="unknown key"):
        DepthNoiseConfig.from_dict({"models": {"metal": "d435"}})
    with pytest.raises(ValueError, match="highlight_angle_deg"):
        SpecularParams.from_dict({"highlight_angle_deg": 95})


def test_apply_rejects_inconsistent_kinds(frame):
    noise = DepthNoise()
    with pytest.raises(ValueError, match="object kinds"):
        noise.apply(frame, KINDS[:2], np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown material"):
        noise.apply(frame, ("general", "glass", "glossy", "glossy", "general"), np.random.default_rng(0))


def test_depth_error_stats_keys(frame, noisy):
    stats = depth_error_stats(noisy[0], frame.depth, frame.segmentation, KINDS)
    assert set(stats) == {"general", "transparent", "glossy", "background"}
    for s in stats.values():
        assert s["bad_frac"] == pytest.approx(s["invalid_frac"] + s["off_frac"])
    clean = depth_error_stats(frame.depth, frame.depth, frame.segmentation, KINDS)
    assert all(s["bad_frac"] == 0 and s["rms_m"] == 0 for s in clean.values())
