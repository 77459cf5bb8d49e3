"""The ``random`` reference agent: uniformly random movement, stops only at the step budget."""

from __future__ import annotations

import numpy as np

from cognav.core.types import Action, EpisodeInfo, Observation

_MOVES = (Action.MOVE_FORWARD, Action.TURN_LEFT, Action.TURN_RIGHT)


class RandomAgent:
    """Picks move_forward/turn_left/turn_right at random (forward twice as likely), and calls
    ``stop`` with probability ``stop_probability`` per step (default never). Seeded per
    episode: the same seed gives the same actions."""

    def __init__(self, seed: int = 0, stop_probability: float = 0.0) -> None:
        self.seed = seed
        self.stop_probability = stop_probability
        self._rng = np.random.default_rng(seed)

    def reset(self, episode_info: EpisodeInfo) -> None:
        self._rng = np.random.default_rng([self.seed, _stable_hash(episode_info.episode_id)])

    def act(self, observation: Observation) -> Action:
        if self.stop_probability > 0 and self._rng.random() < self.stop_probability:
            return Action.STOP
        return _MOVES[int(self._rng.choice(3, p=[0.5, 0.25, 0.25]))]


def _stable_hash(text: str) -> int:
    import zlib

    return zlib.crc32(text.encode())
