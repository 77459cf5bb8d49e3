"""The environments a suite can run in, by the suite's ``env`` key.

:func:`make_env` returns the :class:`~cognav.sim.base.Env` the runner drives and the world's
:class:`~cognav.sim.base.GroundTruth` (for the simulated detector, privileged agents and the
failure analysis; None for a world without one).

* ``sim``: the embedded simulator (:class:`~cognav.sim.env.Simulator`), which is both.
* ``habitat``: habitat-lab's ObjectNav task from the config file ``habitat_config``
  (:class:`~cognav.sim.habitat_env.HabitatEnv`; habitat is imported only here, and
  without habitat-sim and habitat-lab the one-line
  :data:`~cognav.sim.habitat_env.HABITAT_MISSING` error says what to install). One
  environment runs every scene (habitat loads each episode's scene itself), and the
  episodes are habitat's own (:func:`habitat_episode_list`), not cognav scenes x episodes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from cognav.core.errors import CognavError, SpecError

if TYPE_CHECKING:
    from cognav.scenes.scene import Scene
    from cognav.sim.base import Env, GroundTruth
    from cognav.sim.env import SimConfig
    from cognav.sim.episodes import Episode

#: The ``env`` values a suite accepts.
EnvKind = Literal["sim", "habitat"]
ENV_KINDS: tuple[str, ...] = ("sim", "habitat")


def check_env_kind(kind: str) -> None:
    """Raise the one-line CognavError of an environment that cannot run here (``habitat``
    without habitat-sim and habitat-lab); nothing for one that can."""
    if kind == "habitat":
        from cognav.sim.habitat_env import habitat_available

        habitat_available()


def uses_cognav_scenes(kind: str) -> bool:
    """Whether environment ``kind`` runs cognav scenes (``sim``) rather than its own
    dataset's (``habitat``)."""
    return kind == "sim"


def habitat_episode_list(habitat_config: str | None) -> list[Episode]:
    """habitat's own episodes of the task config ``habitat_config``
    (:func:`~cognav.sim.habitat_env.habitat_dataset_episodes`: habitat's ``episode_id`` and
    ``scene_id``, in its dataset's order).

    Raises:
        CognavError: habitat missing, no or an unreadable config, a dataset that does not
            load (one line).
    """
    from cognav.sim.habitat_env import habitat_dataset_episodes

    return habitat_dataset_episodes(habitat_config)


def make_env(
    kind: str, scene: Scene | None, config: SimConfig, *, habitat_config: str | None = None
) -> tuple[Env, GroundTruth | None]:
    """The environment ``kind`` over ``scene`` with the task settings ``config`` (among them
    the measurement protocol, ``config.protocol``, :mod:`cognav.sim.protocols`).
    ``habitat_config``: habitat-lab's task config file (``habitat`` only; habitat picks the
    scene from its episodes, ``scene`` is not used and may be None).

    Raises:
        SpecError: an unknown ``kind``.
        CognavError: a protocol that cannot measure ``scene`` (``semexp`` on a scene that is
            not a SemExp map; one line naming the scene); ``sim`` without a scene;
            ``habitat`` without habitat installed or without ``habitat_config`` (one line).
    """
    if kind == "sim":
        from cognav.sim.env import Simulator

        if scene is None:
            raise CognavError("env sim: needs a scene")
        sim = Simulator(scene, config)
        return sim, sim
    if kind == "habitat":
        from cognav.sim.habitat_env import open_habitat

        return open_habitat(habitat_config, config)
    raise SpecError(f"env: unknown environment {kind!r}; available: {', '.join(ENV_KINDS)}")
