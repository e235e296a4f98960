"""Calling a detector safely: exceptions, invalid output and hangs become error messages.

The harness never trusts a plug-in: :func:`call_detector` returns either a validated
:class:`GraspSet` or a one-line reason, which the episode loop records as a
``detector_error`` attempt. A call that runs past ``timeout_s`` is abandoned: it keeps running
in its daemon thread (Python cannot kill a thread), the attempt is recorded, and the next
call gets a fresh thread. A detector that hangs for ever therefore costs one thread per
attempt, never the run.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from simbench.detectors.base import Observation
from simbench.grasps import GraspSet, InvalidGraspError


@dataclass(frozen=True)
class DetectorCall:
    grasps: GraspSet | None  # validated grasps, or None on error
    error: str  # one line; "" when grasps is set


def _validated(raw: object) -> GraspSet:
    return GraspSet.coerce(raw).validate()


def call_detector(detector: object, obs: Observation, timeout_s: float | None = None) -> DetectorCall:
    """``detector.detect(obs)``, validated, with an optional wall-clock limit."""
    if timeout_s is None:
        try:
            return DetectorCall(_validated(detector.detect(obs)), "")
        except InvalidGraspError as exc:
            return DetectorCall(None, f"invalid grasps: {exc}")
        except Exception as exc:  # a plug-in's bug must not end the run
            return DetectorCall(None, f"{type(exc).__name__}: {exc}")
    box: dict[str, DetectorCall] = {}

    def target() -> None:
        box["result"] = call_detector(detector, obs, None)

    thread = threading.Thread(target=target, name="simbench-detect", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive():
        return DetectorCall(None, f"timeout: detect() ran past {timeout_s:g} s")
    return box["result"]
