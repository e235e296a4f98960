"""Where shipped detector weights live: ``policies/<detector>/`` at the repository root.

Like ``scenes/`` (suites) and ``assets/`` (robot model), weights are files of this repository
authored here — trained by ``simbench train <model>`` and committed with a model card — never
downloaded. A detector loads ``policy_path(name)`` by default and accepts another path as an
constructor keyword (``weights=PATH``; e.g. a ``module:Class`` plug-in subclass).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["POLICIES_DIR", "policy_path", "MissingWeightsError"]

POLICIES_DIR: Path = Path(__file__).resolve().parents[1] / "policies"


class MissingWeightsError(FileNotFoundError):
    """A learned detector's weights file does not exist (one-line message says which)."""


def policy_path(detector: str, filename: str = "model.pt") -> Path:
    """Path of ``policies/<detector>/<filename>``; raises :class:`MissingWeightsError` if absent."""
    path = POLICIES_DIR / detector / filename
    if not path.is_file():
        raise MissingWeightsError(
            f"no weights for detector {detector!r} at {path} (train them with `simbench train {detector}`)")
    return path
