"""Shared value types: poses, camera intrinsics, actions, observations and episode info.

World frame (one for the whole package): x forward, y left, z up, metres; yaw is the
heading in radians, counter-clockwise about +z, 0 along +x. See :mod:`cognav.core.frames`
for conversions from Habitat's y-up frame and to map cells.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float32]
IntArray = npt.NDArray[np.int32]
ByteArray = npt.NDArray[np.uint8]
BoolArray = npt.NDArray[np.bool_]


def wrap_angle(a: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose:
    """Planar agent pose in the world frame: position ``(x, y)`` in metres, ``yaw`` in radians."""

    x: float
    y: float
    yaw: float

    def forward(self, distance: float) -> Pose:
        """The pose ``distance`` metres ahead along the heading."""
        return Pose(
            self.x + distance * math.cos(self.yaw), self.y + distance * math.sin(self.yaw), self.yaw
        )

    def rotated(self, delta: float) -> Pose:
        """The pose turned by ``delta`` radians (counter-clockwise positive)."""
        return Pose(self.x, self.y, wrap_angle(self.yaw + delta))

    def distance_to(self, other: Pose) -> float:
        """Euclidean distance in metres between the two positions."""
        return math.hypot(self.x - other.x, self.y - other.y)


class Action(enum.StrEnum):
    """The six discrete ObjectNav actions (Habitat names)."""

    STOP = "stop"
    MOVE_FORWARD = "move_forward"
    TURN_LEFT = "turn_left"
    TURN_RIGHT = "turn_right"
    LOOK_UP = "look_up"
    LOOK_DOWN = "look_down"


@dataclass(frozen=True)
class Camera:
    """A pinhole RGB-D camera mounted on the agent.

    Defaults are the HM3D ObjectNav sensor: 640x480 pixels, 79 degrees horizontal field of
    view, mounted 0.88 m above the floor. Pixel ``(u, v)`` has ``u`` to the right and ``v``
    down; the optical axis points along the agent's heading, tilted by the observation's
    ``tilt`` (radians, positive looks up).
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 79.0
    height_m: float = 0.88
    min_depth: float = 0.5
    max_depth: float = 5.0

    @property
    def fx(self) -> float:
        """Focal length in pixels (square pixels, so ``fy == fx``)."""
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        return self.fx

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    def intrinsics(self) -> npt.NDArray[np.float64]:
        """The 3x3 intrinsic matrix K."""
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )


@dataclass
class Observation:
    """What the agent perceives after a step.

    ``rgb``: uint8 (H, W, 3). ``depth``: float32 (H, W), metres along the optical axis,
    0.0 where nothing lies within ``[camera.min_depth, camera.max_depth]`` (Habitat clips and
    zeroes invalid readings the same way). ``tilt``: camera pitch in radians (positive up).
    ``instance_ids``: int32 (H, W) ground-truth instance buffer (0 = no object); it is
    privileged and exists only so that a *simulated* detector can read it — agents must go
    through a :class:`~cognav.perception` detector instead.
    """

    rgb: ByteArray
    depth: FloatArray
    pose: Pose
    tilt: float
    collided: bool
    step: int
    camera: Camera = field(default_factory=Camera)
    instance_ids: IntArray | None = None


@dataclass(frozen=True)
class Detection:
    """One detected object in a frame: ``mask`` bool (H, W), ``label`` a canonical category
    name, ``score`` in [0, 1]. Produced by a :class:`~cognav.perception.Detector`."""

    mask: BoolArray
    label: str
    score: float


@dataclass(frozen=True)
class EpisodeInfo:
    """What an agent is told at the start of an episode: the target category only."""

    episode_id: str
    scene_id: str
    object_category: str
    max_steps: int = 500
