"""Where shipped detector weights live: ``simbench/policies/<detector>/``, inside the package.

Like ``simbench/scenes/`` (suites) and ``simbench/assets/`` (robot model), weights are files of
this repository, packaged with it (:mod:`simbench.resources`), authored here — trained by ``simbench train <model>`` and committed with a model card — never
downloaded. A detector loads ``policy_path(name)`` by default and accepts another path as an
constructor keyword (``weights=PATH``; e.g. a ``module:Class`` plug-in subclass).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from simbench.resources import package_path

__all__ = ["POLICIES_DIR", "MissingWeightsError", "policy_path", "weights_digest"]

POLICIES_DIR: Path = package_path("policies")


class MissingWeightsError(FileNotFoundError):
    """A learned detector's weights file does not exist (one-line message says which)."""


def policy_path(detector: str, filename: str = "model.pt") -> Path:
    """Path of ``simbench/policies/<detector>/<filename>``; raises :class:`MissingWeightsError` if absent."""
    path = POLICIES_DIR / detector / filename
    if not path.is_file():
        raise MissingWeightsError(
            f"no weights for detector {detector!r} at {path} (train them with `simbench train {detector}`)")
    return path


def weights_digest(detector: Any) -> str:
    """SHA-256 (16 hex) of the weights file a detector loaded, "" for one without weights.

    A learned detector keeps the path it loaded in ``detector.weights``. The digest joins a
    run's configuration hash, so a run resumed after the weights changed (retrained, another
    ``weights=``) is refused instead of mixing episodes of two models in one table.
    """
    path = getattr(detector, "weights", None)
    if not isinstance(path, (str, Path)) or not Path(path).is_file():
        return ""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]
