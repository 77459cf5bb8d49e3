"""The environments a suite can run in, by the suite's ``env`` key.

:func:`make_env` returns the :class:`~cognav.sim.base.Env` the runner drives and the world's
:class:`~cognav.sim.base.GroundTruth` (for the simulated detector, privileged agents and the
failure analysis; None for a world without one).

* ``sim``: the embedded simulator (:class:`~cognav.sim.env.Simulator`), which is both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from cognav.core.errors import SpecError

if TYPE_CHECKING:
    from cognav.scenes.scene import Scene
    from cognav.sim.base import Env, GroundTruth
    from cognav.sim.env import SimConfig

#: The ``env`` values a suite accepts.
EnvKind = Literal["sim"]
ENV_KINDS: tuple[str, ...] = ("sim",)


def make_env(kind: str, scene: Scene, config: SimConfig) -> tuple[Env, GroundTruth | None]:
    """The environment ``kind`` over ``scene`` with the task settings ``config`` (among them
    the measurement protocol, ``config.protocol``, :mod:`cognav.sim.protocols`).

    Raises:
        SpecError: an unknown ``kind``.
        CognavError: a protocol that cannot measure ``scene`` (``semexp`` on a scene that is
            not a SemExp map; one line naming the scene).
    """
    if kind == "sim":
        from cognav.sim.env import Simulator

        sim = Simulator(scene, config)
        return sim, sim
    raise SpecError(f"env: unknown environment {kind!r}; available: {', '.join(ENV_KINDS)}")
