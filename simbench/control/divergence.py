"""Whether the physics state can still be trusted.

MuJoCo does not raise on divergence: on a bad (non-finite or huge) qpos, qvel or qacc it resets
the state and only counts a warning in ``data.warning``. A state is diverged when one of those
counters rose since a reference count, or when the position or velocity is not finite.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = ["divergence", "divergence_warnings"]

_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
             mujoco.mjtWarning.mjWARN_BADQACC)


def divergence_warnings(data: Any) -> int:
    """Bad qpos / qvel / qacc warnings counted in ``data`` so far."""
    return sum(int(data.warning[w].number) for w in _WARNINGS)


def divergence(data: Any, warnings_before: int = 0) -> str:
    """Why the state of ``data`` is not trustworthy, "" when it is.

    ``warnings_before``: :func:`divergence_warnings` at the start of the span being checked
    (an attempt), so that a warning already judged earlier is not counted twice.
    """
    if divergence_warnings(data) > warnings_before:
        names = [w.name for w in _WARNINGS if data.warning[w].number > 0]
        return f"MuJoCo warning {', '.join(names)}"
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        return "non-finite physics state"
    return ""
