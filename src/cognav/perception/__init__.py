"""Perception: the :class:`Detector` protocol and the embedded simulated detector.

* :class:`Detector` (``reset(seed)``, ``detect(observation) -> list[Detection]``) is what
  agents call; real open-vocabulary backends implement it from ``observation.rgb``,
  ``depth`` and ``camera``.
* :class:`SimDetector` reads the simulator's instance buffer through a seeded, calibrated
  noise model whose errors persist like a real segmenter's (misses per frame; confusions
  held per instance and view; false positives anchored on objects and surfaces; eroded
  masks); see :mod:`cognav.perception.sim_detector` and ``docs/perception.md``.
* :class:`GTDetector` gives perfect labels (the ``gt`` ablation).
* :class:`DetectionEvaluator` measures per-category precision and recall of any detector.
"""

from cognav.perception.base import Detector
from cognav.perception.sim_detector import (
    DEFAULT_CONFUSIONS,
    REFERENCE_PIXELS,
    CategoryCounts,
    DetectionEvaluator,
    GTDetector,
    GTDetectorConfig,
    SimDetector,
    SimDetectorConfig,
)

__all__ = [
    "DEFAULT_CONFUSIONS",
    "REFERENCE_PIXELS",
    "CategoryCounts",
    "DetectionEvaluator",
    "Detector",
    "GTDetector",
    "GTDetectorConfig",
    "SimDetector",
    "SimDetectorConfig",
]
