"""The detector contract: what a grasp detector is given and what it must return.

A detector sees one wrist RGB-D frame as an :class:`Observation` (plain numpy arrays, never
MuJoCo handles) and returns a :class:`~simbench.api.grasps.GraspSet` in the **camera frame**
(OpenCV: x right, y down, z forward; metres). Contract of :meth:`Detector.detect`:

- any number of grasps, including none (the harness then records ``no_grasp``);
- order does not matter: the harness sorts by score and executes the highest-scoring grasp
  the arm can reach;
- every row must pass :meth:`GraspSet.validate` (shape ``(N, 17)``, finite, proper rotation,
  ``0 <= width <= 0.085``, ``depth >= 0``); any invalid row, or an exception raised by
  ``detect``, makes that attempt a ``detector_error`` outcome;
- ``detect`` must not keep references to the observation's arrays between calls.

``reset(seed)`` is called once before each episode so stochastic detectors are reproducible.
Only detectors declaring ``needs_privileged = True`` (oracles, debugging) get
:attr:`Observation.privileged`; their results are labelled as privileged in reports.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from simbench.api.grasps import GraspSet

__all__ = ["Observation", "Privileged", "Detector", "DetectorLike", "Mesh"]

Mesh = tuple[NDArray[np.float64], NDArray[np.int64]]
"""``(vertices (V, 3) float64, faces (F, 3) int)`` in the object's own frame, metres."""


def _check(cond: bool, what: str) -> None:
    if not cond:
        raise ValueError(what)


@dataclass(frozen=True, eq=False)
class Privileged:
    """Simulator ground truth for oracle detectors (object ``i`` below is the i-th entry).

    - ``clean_depth``: (H, W) float32 metres, noise-free, 0 where nothing is hit;
    - ``segmentation``: (H, W) int32, the scene object index of each pixel, −1 elsewhere;
    - ``object_ids``: (N,) int, the scene object index of each listed object (the values
      ``segmentation`` uses, and what a grasp's ``object_id`` column should carry). Only
      objects still in the workspace are listed, so these need not be ``0..N−1``;
    - ``object_names``, ``object_kinds`` (material: general / glossy / transparent);
    - ``object_poses``: (N, 4, 4) world-from-object transforms;
    - ``object_meshes``: N visual meshes ``(vertices, faces)`` in the object frame;
    - ``table_height``: world z of the table top, metres.
    """

    clean_depth: NDArray[np.float32]
    segmentation: NDArray[np.int32]
    object_ids: NDArray[np.int64]
    object_names: tuple[str, ...]
    object_poses: NDArray[np.float64]
    object_meshes: tuple[Mesh, ...]
    object_kinds: tuple[str, ...]
    table_height: float

    def __post_init__(self) -> None:
        n, shape = len(self.object_ids), self.clean_depth.shape
        _check(len(shape) == 2, f"clean_depth must be (H, W), got {shape}")
        _check(self.segmentation.shape == shape,
               f"segmentation {self.segmentation.shape} != depth {shape}")
        _check(self.object_poses.shape == (n, 4, 4),
               f"object_poses must be ({n}, 4, 4), got {self.object_poses.shape}")
        per_object = (("object_names", self.object_names), ("object_meshes", self.object_meshes),
                      ("object_kinds", self.object_kinds))
        for name, seq in per_object:
            _check(len(seq) == n, f"{name} has {len(seq)} entries, object_ids has {n}")

    def index_of(self, object_id: int) -> int:
        """Position of scene object ``object_id`` in the per-object fields (KeyError if absent)."""
        hits = np.flatnonzero(np.asarray(self.object_ids) == object_id)
        if hits.size == 0:
            raise KeyError(f"object id {object_id} not in the workspace")
        return int(hits[0])


@dataclass(frozen=True, eq=False)
class Observation:
    """One wrist RGB-D frame as the detector gets it.

    - ``rgb``: (H, W, 3) uint8;
    - ``depth``: (H, W) float32 metres, noisy like the real sensor, 0 = invalid;
    - ``K``: (3, 3) intrinsics ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``; a pixel (u, v) with
      depth d back-projects to ``d · K⁻¹ [u, v, 1]ᵀ`` in the camera frame;
    - ``world_T_cam``: (4, 4) world-from-camera transform, camera frame OpenCV;
    - ``privileged``: ground truth, only for detectors with ``needs_privileged = True``.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    K: NDArray[np.float64]
    world_T_cam: NDArray[np.float64]
    privileged: Privileged | None = None

    def __post_init__(self) -> None:
        _check(self.rgb.ndim == 3 and self.rgb.shape[2] == 3 and self.rgb.dtype == np.uint8,
               f"rgb must be (H, W, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        _check(self.depth.shape == self.rgb.shape[:2] and self.depth.dtype == np.float32,
               f"depth must be {self.rgb.shape[:2]} float32, "
               f"got {self.depth.shape} {self.depth.dtype}")
        _check(np.shape(self.K) == (3, 3), f"K must be (3, 3), got {np.shape(self.K)}")
        _check(np.shape(self.world_T_cam) == (4, 4),
               f"world_T_cam must be (4, 4), got {np.shape(self.world_T_cam)}")

    @property
    def height(self) -> int:
        """Image rows H."""
        return int(self.depth.shape[0])

    @property
    def width(self) -> int:
        """Image columns W."""
        return int(self.depth.shape[1])

    @property
    def cam_T_world(self) -> NDArray[np.float64]:
        """Camera-from-world transform (rigid inverse of ``world_T_cam``)."""
        T = np.asarray(self.world_T_cam, dtype=np.float64)
        inv = np.eye(4)
        inv[:3, :3] = T[:3, :3].T
        inv[:3, 3] = -T[:3, :3].T @ T[:3, 3]
        return inv


@runtime_checkable
class DetectorLike(Protocol):
    """Structural type the harness accepts: plugins need not subclass :class:`Detector`."""

    name: str
    needs_privileged: bool

    def detect(self, obs: Observation) -> GraspSet: ...

    def reset(self, seed: int) -> None: ...


class Detector(abc.ABC):
    """Base class for grasp detectors; subclass and implement :meth:`detect`.

    Class attributes: ``name`` (registry name, set by ``@register`` when empty) and
    ``needs_privileged`` (request :class:`Privileged` ground truth). Constructor keyword
    arguments are the detector's options (``get_detector(spec, **kwargs)`` passes them).
    """

    name: ClassVar[str] = ""
    needs_privileged: ClassVar[bool] = False

    def reset(self, seed: int) -> None:  # noqa: B027 - optional hook, default no-op
        """Re-seed internal randomness before an episode (default: nothing to do)."""

    @abc.abstractmethod
    def detect(self, obs: Observation) -> GraspSet:
        """Grasps for this frame, camera frame, any number (see the module contract)."""
