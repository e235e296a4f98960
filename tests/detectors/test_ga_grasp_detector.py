"""The shipped GA-Grasp detector (simbench/policies/ga_grasp/model.pt) on real rendered wrist frames."""

from __future__ import annotations

import numpy as np
import pytest
from frames import fraction_on_objects, rendered_frame

from simbench.api import get_detector
from simbench.api.weights import MissingWeightsError, policy_path


@pytest.fixture(scope="module")
def detector():
    return get_detector("ga_grasp")


def test_shipped_weights_give_valid_grasps_on_objects(detector) -> None:
    obs = rendered_frame("general", 1)
    detector.reset(0)
    gs = detector.detect(obs).validate()
    assert 5 <= len(gs) <= detector.top_k
    # Grasp centres on the visible object surfaces, not on the table.
    assert fraction_on_objects(gs, obs) >= 0.8
    # Widths within the 2F-85 stroke and scores sorted usable by the harness.
    assert np.all((gs.widths > 0.0) & (gs.widths <= 0.085))
    # Deterministic given the episode seed.
    detector.reset(0)
    np.testing.assert_array_equal(detector.detect(obs).array, gs.array)


def test_transparent_frame_runs(detector) -> None:
    obs = rendered_frame("transparent", 1)
    detector.reset(0)
    gs = detector.detect(obs).validate()
    assert len(gs) >= 1
    assert fraction_on_objects(gs, obs) >= 0.5


def test_missing_weights_is_a_clear_error() -> None:
    with pytest.raises(MissingWeightsError, match="simbench train no_such_model"):
        policy_path("no_such_model")


def test_hole_margin_widens_only_grasps_that_enclose_missing_depth() -> None:
    # Collision check, outline and blind-finger tests off (all read the widths), so both runs keep the same
    # grasps in the same order (NMS ignores widths) and only the widths can differ: by
    # hole_margin, or up to the 85 mm stroke.
    obs = rendered_frame("transparent", 1)
    base, wide = (get_detector("ga_grasp", fill_holes_px=15, hole_margin=m, collision_check=False,
                               oblique_score=1.0, blind_score=1.0) for m in (0.0, 0.02))
    base.reset(0)
    wide.reset(0)
    a, b = base.detect(obs), wide.detect(obs)
    np.testing.assert_array_equal(a.translations, b.translations)
    grown = b.widths - a.widths
    expected = np.minimum(a.widths + 0.02, 0.085) - a.widths
    assert np.all(np.isclose(grown, 0.0) | np.isclose(grown, expected))
    assert np.isclose(grown, 0.02).sum() >= 3  # the glass frame has grasps next to its holes
    assert np.isclose(grown, 0.0).sum() >= 1  # and grasps that enclose only measured depth


def test_bad_hole_filling_options_are_one_line_errors() -> None:
    with pytest.raises(ValueError, match="input_fill_min_share"):
        get_detector("ga_grasp", input_fill_min_share=1.5)
    with pytest.raises(ValueError, match="fill_holes_px"):
        get_detector("ga_grasp", fill_holes_px=-1)


def test_deepen_and_recentre_move_grasps_only_as_documented() -> None:
    obs = rendered_frame("general", 1)
    plain, deep, centred = (get_detector("ga_grasp", **o) for o in
                            ({"recentre": False, "deepen_to": 0.0}, {"recentre": False, "deepen_to": 0.04},
                             {"recentre": True, "deepen_to": 0.0}))
    for det in (plain, deep, centred):
        det.reset(0)
    a, b, c = plain.detect(obs).validate(), deep.detect(obs).validate(), centred.detect(obs).validate()
    # deepen_to: never shallower than the network's 1-4 cm bins, most at 4 cm, none deeper.
    assert np.all((b.depths >= 0.01 - 1e-6) & (b.depths <= 0.04 + 1e-6))
    assert np.mean(np.isclose(b.depths, 0.04)) > np.mean(np.isclose(a.depths, 0.04))
    # recentre: the moved centres still sit on the objects, and the widths in the stroke.
    assert fraction_on_objects(c, obs) >= 0.8
    assert np.all(c.widths <= 0.085)
    with pytest.raises(ValueError, match="deepen_to"):
        get_detector("ga_grasp", deepen_to=-0.01)


def test_repeat_score_demotes_the_last_best_grasp_until_reset() -> None:
    """The same frame twice, the point sampler re-seeded in between (a grasp that left its
    object in place): off, the detector returns the same grasps; with repeat_score the first
    call's best comes back at half its score and another grasp leads; reset() forgets it."""
    from simbench.geometry.antipodal import rotation_angle

    obs = rendered_frame("general", 1)
    plain = get_detector("ga_grasp")
    plain.reset(0)
    a = plain.detect(obs)
    plain._rng = np.random.default_rng(0)
    np.testing.assert_array_equal(plain.detect(obs).array, a.array)
    det = get_detector("ga_grasp[repeat_score=0.5]")
    det.reset(0)
    first = det.detect(obs)
    np.testing.assert_array_equal(first.array, a.array)            # a fresh episode: no memory
    det._rng = np.random.default_rng(0)
    second = det.detect(obs)
    R0, t0 = first.rotations[0], first.translations[0]
    merged = ((np.linalg.norm(second.translations - t0, axis=1) < 0.03)
              & (rotation_angle(R0[None], second.rotations) < np.deg2rad(30.0)))
    assert not merged[0]
    same = np.flatnonzero(np.all(second.array[:, 1:] == first.array[0, 1:], axis=1))
    assert same.size == 1 and second.scores[same[0]] == pytest.approx(0.5 * first.scores[0], rel=1e-6)
    det.reset(0)
    np.testing.assert_array_equal(det.detect(obs).array, a.array)
    with pytest.raises(ValueError, match="repeat_score"):
        get_detector("ga_grasp[repeat_score=1.5]")
