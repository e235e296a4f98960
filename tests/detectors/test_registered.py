"""One sweep over every registered detector: its typed config, and ``detect()`` on a real frame.

Each built-in must declare a frozen ``Config`` dataclass whose every field has a one-line
doc, build from its bare name, and turn the first rendered wrist frame of table4 general
scene 1 into a valid, non-empty GraspSet, the same one again after ``reset`` with the same
seed. A detector that does not need privileged data gets the frame without ground truth.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from frames import rendered_frame

from simbench.api.config import config_docs
from simbench.api.registry import detector_factory, get_detector, list_detectors

NAMES = [name for name, _ in list_detectors()]


def test_every_builtin_is_registered() -> None:
    assert {"oracle", "antipodal", "ga_grasp", "ggcnn", "grconvnet", "locnet", "hudr", "monodepth"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_config_is_typed_and_documented(name: str) -> None:
    config = getattr(detector_factory(name), "Config", None)
    assert dataclasses.is_dataclass(config), f"{name} declares no Config dataclass"
    assert config.__dataclass_params__.frozen, f"{name}'s Config is not frozen"  # type: ignore[union-attr]
    top = [f for f in dataclasses.fields(config)]  # type: ignore[arg-type]
    undocumented = [f.name for f in top if not f.metadata.get("doc")]
    assert not undocumented, f"{name}: fields without a doc: {undocumented}"
    assert config_docs(config)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", NAMES)
def test_detect_on_a_rendered_frame(name: str) -> None:
    det = get_detector(name)
    obs = rendered_frame("general", 1)
    if not det.needs_privileged:
        obs = dataclasses.replace(obs, privileged=None)
    det.reset(3)
    first = det.detect(obs).validate()
    det.reset(3)
    again = det.detect(obs).validate()
    assert len(first) > 0, f"{name} found no grasp on a table of 3 objects"
    np.testing.assert_array_equal(first.array, again.array)


def test_registry_summaries_are_the_class_docstrings() -> None:
    """`simbench detectors` lists built-ins from the registry table without importing them."""
    from simbench.api.registry import builtin_summaries

    assert builtin_summaries() == [(n, d) for n, d in list_detectors() if n in dict(builtin_summaries())]
