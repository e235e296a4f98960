"""Grasp NMS: the lazy variant keeps exactly what NMS on the exact scores keeps, computing fewer."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simbench.geometry.antipodal import grasp_nms, lazy_grasp_nms


def _grasps(seed: int, n: int = 600) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Clustered grasps (so NMS suppresses most), scores, and factors of 1 or ½ like step 4's."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-0.1, 0.1, (12, 3))
    t = centres[rng.integers(0, 12, n)] + rng.normal(0, 0.01, (n, 3))
    R = Rotation.from_rotvec(rng.normal(0, 0.3, (n, 3))).as_matrix()
    scores = rng.uniform(0, 1, n).round(2)                      # ties: the stable order decides
    factor = np.where(rng.uniform(size=n) < 0.4, 0.5, 1.0)
    return R, t, scores, factor


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("max_keep", [None, 5])
def test_lazy_nms_keeps_what_nms_keeps_on_the_exact_scores(seed, max_keep) -> None:
    R, t, scores, factor = _grasps(seed)
    asked: list[int] = []

    def exact(i: np.ndarray) -> np.ndarray:
        asked.extend(i.tolist())
        return scores[i] * factor[i]

    keep, got = lazy_grasp_nms(R, t, scores, exact, 0.03, 30.0, max_keep, batch=16)
    want = grasp_nms(R, t, scores * factor, 0.03, 30.0, max_keep)
    np.testing.assert_array_equal(keep, want)
    np.testing.assert_array_equal(got[keep], (scores * factor)[keep])
    assert len(set(asked)) == len(asked) < len(scores) / 2     # each once, most never


def test_negative_bounds_compute_every_score() -> None:
    R, t, scores, factor = _grasps(3, n=50)
    keep, got = lazy_grasp_nms(R, t, scores - 0.5, lambda i: (scores[i] - 0.5) * factor[i])
    np.testing.assert_array_equal(keep, grasp_nms(R, t, (scores - 0.5) * factor))
    np.testing.assert_array_equal(got, (scores - 0.5) * factor)
