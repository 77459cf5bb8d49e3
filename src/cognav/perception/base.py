"""The :class:`Detector` protocol: one observation in, a list of detections out.

A detector turns what the agent sees into :class:`~cognav.core.types.Detection` objects
(``mask`` bool (H, W) over the observation's image, ``label`` a canonical category name from
:mod:`cognav.scenes.categories`, ``score`` in [0, 1]). The signature takes the whole
:class:`~cognav.core.types.Observation` rather than loose arrays: a real open-vocabulary
backend (Grounded-SAM, YOLO-World, ...) reads ``observation.rgb`` (uint8 (H, W, 3)),
``observation.depth`` (float32 (H, W), metres) and ``observation.camera`` from it, while the
simulated detector reads the world's instance buffer through an :class:`InstanceTruth` it
was handed when built (the observations agents get carry no ground truth). Both sit behind
the same protocol, so an agent never knows which one it has.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol, runtime_checkable

from cognav.core.types import Detection, IntArray, Observation


@runtime_checkable
class Detector(Protocol):
    """An object detector/segmenter used by agents.

    ``reset(seed)`` is called at the start of every episode with the episode's seed; a
    stochastic detector must then give the same detections for the same observations (the
    same episode seed gives the same episode). ``detect(observation)`` returns the objects
    found in that frame, every mask with the observation's image shape.
    """

    def reset(self, seed: int) -> None:
        """Start a new episode; all randomness from here on flows from ``seed``."""
        ...

    def detect(self, observation: Observation) -> list[Detection]:
        """The detections in one frame, highest score first."""
        ...


@runtime_checkable
class InstanceTruth(Protocol):
    """The part of a world's ground truth a simulated detector reads (a subset of
    :class:`cognav.sim.base.GroundTruth`): ``instance_categories()`` — instance id →
    category; ``instance_ids()`` — the int32 (H, W) instance buffer of the last observation
    (0 = no object), None before the first."""

    def instance_categories(self) -> Mapping[int, str]: ...

    def instance_ids(self) -> IntArray | None: ...
