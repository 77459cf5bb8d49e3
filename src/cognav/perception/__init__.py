"""Perception: the :class:`Detector` protocol and the embedded simulated detector.

* :class:`Detector` (``reset(seed)``, ``detect(observation) -> list[Detection]``) is what
  agents call; real open-vocabulary backends implement it from ``observation.rgb``,
  ``depth`` and ``camera``.
* :class:`SimDetector` reads the simulator's instance buffer through a seeded, calibrated
  noise model (misses, confusions, false positives, eroded masks); see
  :mod:`cognav.perception.sim_detector` and ``docs/perception.md``.
* :class:`DetectionEvaluator` measures per-category precision and recall of any detector.
"""

from cognav.perception.base import Detector
from cognav.perception.sim_detector import (
    DEFAULT_CONFUSIONS,
    REFERENCE_PIXELS,
    CategoryCounts,
    DetectionEvaluator,
    SimDetector,
    SimDetectorConfig,
)

__all__ = [
    "DEFAULT_CONFUSIONS",
    "REFERENCE_PIXELS",
    "CategoryCounts",
    "DetectionEvaluator",
    "Detector",
    "SimDetector",
    "SimDetectorConfig",
]
