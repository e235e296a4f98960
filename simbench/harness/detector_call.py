"""Calling a detector safely: exceptions, invalid output and hangs become error messages.

The harness never trusts a plug-in: :func:`call_detector` returns either a validated
:class:`GraspSet` or a one-line reason, which the episode loop records as a
``detector_error`` attempt. A call that runs past ``timeout_s`` is abandoned: it keeps running
in its daemon thread (Python cannot kill a thread), the attempt is recorded, and the next
call gets a fresh thread. A detector that hangs for ever therefore costs one thread per
attempt, never the run (a hang that holds the GIL is caught by the runner's episode watchdog,
which replaces the worker process).

Every finished call is also handed to the listeners of :func:`recording` (in the calling
thread, in call order), so the runner can attach the reason and its kind (``raised``,
``invalid``, ``timeout``) to the attempt rows and count faults without the episode loop
having to carry them.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from simbench.api.detector import Observation
from simbench.api.grasps import GraspSet, InvalidGraspError

__all__ = ["ERROR_KINDS", "DetectorCall", "call_detector", "recording"]

ERROR_KINDS: tuple[str, ...] = ("raised", "invalid", "timeout")


@dataclass(frozen=True)
class DetectorCall:
    grasps: GraspSet | None  # validated grasps, or None on error
    error: str  # one line; "" when grasps is set
    kind: str = "ok"  # "ok" or one of ERROR_KINDS


_listeners: list[Callable[[DetectorCall], None]] = []


@contextmanager
def recording(on_call: Callable[[DetectorCall], None] | None = None) -> Iterator[list[DetectorCall]]:
    """Collect every :func:`call_detector` result made inside the block, in call order;
    ``on_call`` (optional) is called with each as it returns."""
    calls: list[DetectorCall] = []

    def listener(call: DetectorCall) -> None:
        calls.append(call)
        if on_call is not None:
            on_call(call)

    _listeners.append(listener)
    try:
        yield calls
    finally:
        _listeners.remove(listener)


def _validated(raw: object) -> GraspSet:
    return GraspSet.coerce(raw).validate()


def _one_line(text: str) -> str:
    return " ".join(str(text).split())[:300]


def _call(detector: object, obs: Observation) -> DetectorCall:
    try:
        return DetectorCall(_validated(detector.detect(obs)), "")  # type: ignore[attr-defined]
    except InvalidGraspError as exc:
        return DetectorCall(None, _one_line(f"invalid grasps: {exc}"), "invalid")
    except Exception as exc:  # noqa: BLE001 - a plug-in's bug must not end the run
        return DetectorCall(None, _one_line(f"{type(exc).__name__}: {exc}"), "raised")


def _call_with_timeout(detector: object, obs: Observation, timeout_s: float) -> DetectorCall:
    box: dict[str, DetectorCall] = {}

    def target() -> None:
        box["result"] = _call(detector, obs)

    thread = threading.Thread(target=target, name="simbench-detect", daemon=True)
    thread.start()
    thread.join(timeout_s)
    if thread.is_alive() or "result" not in box:
        cancel = getattr(detector, "cancel", None)  # e.g. a remote detector kills its server
        if callable(cancel):
            cancel()
        return DetectorCall(None, f"timeout: detect() ran past {timeout_s:g} s", "timeout")
    return box["result"]


def call_detector(detector: object, obs: Observation, timeout_s: float | None = None) -> DetectorCall:
    """``detector.detect(obs)``, validated, with an optional wall-clock limit."""
    result = _call(detector, obs) if timeout_s is None else _call_with_timeout(detector, obs, timeout_s)
    for listener in _listeners:
        listener(result)
    return result
