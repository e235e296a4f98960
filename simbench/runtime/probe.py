"""The driver's one build of the detector, before any worker starts: fail early, and learn
what the manifest records and the configuration hashes (weights, resolved config, server)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any, TypeVar

from simbench.api.weights import weights_digest

C = TypeVar("C")  # a RunConfig (simbench.runtime.run), which imports this module

__all__ = ["DetectorInfo", "describe_detector", "worker_detector"]


@dataclass(frozen=True)
class DetectorInfo:
    """What the driver learns by building the detector once, before any worker starts."""

    name: str
    needs_privileged: bool
    cls: str  # module.Class
    weights: str  # weights_digest, "" without weights
    config: dict[str, Any] | None  # the resolved Config as JSON data; None when the class has none
    sealed: bool = False  # it runs in its own process behind the detector protocol
    server: dict[str, Any] | None = None  # what that server reported (name, version, pid)

    def apply(self, cfg: C) -> C:
        """``cfg`` with this detector's weights digest and resolved config, both hashed."""
        text = json.dumps(self.config, sort_keys=True) if self.config is not None else ""
        return dataclasses.replace(cfg, detector_weights=self.weights, detector_config=text)  # type: ignore[type-var]

    def manifest(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": self.name, "needs_privileged": self.needs_privileged, "class": self.cls}
        if self.config is not None:
            out["config"] = self.config
        if self.sealed:
            out["sealed"] = True
            out["server"] = self.server
        return out



def worker_detector(spec: str, sealed: bool) -> str:
    """The spec the workers build: ``spec`` itself, or with ``sealed`` served by a fresh
    interpreter (``exec:`` and ``remote:`` specs are sealed already)."""
    from simbench.protocol.remote import sealed_spec

    return sealed_spec(spec) if sealed else spec



def describe_detector(spec: str, sealed: bool = False) -> DetectorInfo:
    """Build the detector of ``spec`` once (fails here on a bad spec, missing weights, a
    privileged detector asked to run sealed...) and describe it; workers build their own."""
    from simbench.api.config import config_dict
    from simbench.api.registry import REMOTE_PREFIXES, get_detector

    det = get_detector(worker_detector(spec, sealed))
    try:
        config = getattr(det, "config", None)
        remote = spec.startswith(REMOTE_PREFIXES) or sealed
        return DetectorInfo(name=getattr(det, "name", spec),
                            needs_privileged=bool(getattr(det, "needs_privileged", False)),
                            cls=f"{type(det).__module__}.{type(det).__qualname__}", weights=weights_digest(det),
                            config=config_dict(config) if dataclasses.is_dataclass(config) else None,
                            sealed=remote, server=getattr(det, "server", None) if remote else None)
    finally:
        close = getattr(det, "close", None)
        if callable(close):
            close()  # a served detector's process is not left behind
