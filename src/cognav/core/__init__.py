"""Shared value types and frame conventions (:mod:`.types`, :mod:`.frames`)."""

from cognav.core.errors import CognavError, InputFileError, SpecError, UnknownCategoryError
from cognav.core.frames import (
    GridFrame,
    habitat_to_world,
    quaternion_to_yaw,
    world_to_habitat,
    yaw_to_quaternion,
)
from cognav.core.types import Action, Camera, Detection, EpisodeInfo, Observation, Pose, wrap_angle

__all__ = [
    "Action",
    "Camera",
    "CognavError",
    "Detection",
    "EpisodeInfo",
    "GridFrame",
    "InputFileError",
    "Observation",
    "Pose",
    "SpecError",
    "UnknownCategoryError",
    "habitat_to_world",
    "quaternion_to_yaw",
    "world_to_habitat",
    "wrap_angle",
    "yaw_to_quaternion",
]
