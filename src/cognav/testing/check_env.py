"""A conformance check for :class:`~cognav.sim.base.Env` implementations, in the spirit of
Gymnasium's ``check_env``: run it on a new environment adapter before trusting its numbers.

``check_env(env, episode)`` resets and steps ``env`` through a fixed action script twice and
raises :class:`EnvCheckError` naming the first broken promise:

* types and shapes: ``rgb`` uint8 (H, W, 3), ``depth`` float32 (H, W) matching the camera,
  finite poses and tilt, ``step`` counting from 0, ``collided`` a bool;
* no ground truth in observations (``instance_ids`` is None);
* determinism: the same episode and actions give identical observations and results;
* episode end: ``done`` after STOP, ``step`` after the end raises a
  :class:`~cognav.core.errors.CognavError`, the step budget ends an episode, ``result()``
  has finite SPL/SoftSPL in [0, 1] and counts the steps taken, ``path`` holds one pose per
  step plus the start.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from cognav.core.errors import CognavError
from cognav.core.types import Action, Observation
from cognav.sim.base import Env

if TYPE_CHECKING:
    from cognav.sim.episodes import Episode

#: The default action script: every action but STOP, then STOP.
DEFAULT_ACTIONS: tuple[Action, ...] = (
    Action.TURN_LEFT,
    Action.MOVE_FORWARD,
    Action.TURN_RIGHT,
    Action.LOOK_DOWN,
    Action.LOOK_UP,
    Action.MOVE_FORWARD,
    Action.MOVE_FORWARD,
    Action.STOP,
)


class EnvCheckError(AssertionError):
    """An environment broke a promise of the :class:`~cognav.sim.base.Env` protocol."""


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise EnvCheckError(what)


def check_observation(obs: Observation, step: int) -> None:
    """Check one observation's types, shapes and values (``step``: the expected index)."""
    cam = obs.camera
    _require(isinstance(obs, Observation), f"observation is a {type(obs).__name__}")
    _require(
        obs.rgb.dtype == np.uint8 and obs.rgb.shape == (cam.height, cam.width, 3),
        f"rgb must be uint8 ({cam.height}, {cam.width}, 3), got {obs.rgb.dtype} {obs.rgb.shape}",
    )
    _require(
        obs.depth.dtype == np.float32 and obs.depth.shape == (cam.height, cam.width),
        f"depth must be float32 ({cam.height}, {cam.width}), got "
        f"{obs.depth.dtype} {obs.depth.shape}",
    )
    _require(bool(np.isfinite(obs.depth).all()), "depth holds NaN or inf (use 0 for no reading)")
    _require(
        bool((obs.depth >= 0).all()) and float(obs.depth.max(initial=0.0)) <= cam.max_depth + 1e-4,
        f"depth must lie in 0 or [min_depth, max_depth] = [{cam.min_depth}, {cam.max_depth}]",
    )
    pose = obs.pose
    _require(
        all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw, obs.tilt)),
        f"pose/tilt must be finite, got {pose} tilt {obs.tilt}",
    )
    _require(-math.pi <= pose.yaw < math.pi + 1e-9, f"yaw must lie in [-pi, pi), got {pose.yaw}")
    _require(isinstance(obs.collided, bool), "collided must be a bool")
    _require(obs.step == step, f"observation step {obs.step}, expected {step}")
    _require(obs.instance_ids is None, "observations must not carry the instance buffer")


def _run(env: Env, episode: Episode, actions: Sequence[Action]) -> list[Observation]:
    obs = env.reset(episode)
    check_observation(obs, 0)
    _require(not env.done, "done right after reset")
    _require(env.steps == 0 and len(env.path) == 1, "reset must leave 0 steps and a 1-pose path")
    out = [obs]
    for i, action in enumerate(actions, start=1):
        if env.done:
            break
        obs = env.step(action)
        check_observation(obs, i)
        out.append(obs)
    return out


def _same(a: Observation, b: Observation) -> bool:
    return (
        np.array_equal(a.rgb, b.rgb)
        and np.array_equal(a.depth, b.depth)
        and a.pose == b.pose
        and a.tilt == b.tilt
        and a.collided == b.collided
    )


def check_env(env: Env, episode: Episode, actions: Sequence[Action] = DEFAULT_ACTIONS) -> None:
    """Check that ``env`` keeps the :class:`~cognav.sim.base.Env` promises on ``episode``.

    ``actions`` should end with STOP. Raises :class:`EnvCheckError` naming what is wrong.
    """
    _require(isinstance(env, Env), f"{type(env).__name__} does not implement the Env protocol")
    _require(bool(env.scene_name), "scene_name is empty")
    first = _run(env, episode, actions)
    res = env.result()
    _require(env.done, "not done after the action script (it should end with STOP)")
    _require(res.called_stop == (Action.STOP in actions[: len(first) - 1]), "called_stop wrong")
    _require(res.steps == env.steps == len(first) - 1, "result().steps must count the steps")
    _require(len(env.path) == env.steps + 1, "path must hold the start and one pose per step")
    _require(0.0 <= res.spl <= 1.0 and 0.0 <= res.soft_spl <= 1.0, "SPL/SoftSPL outside [0, 1]")
    _require(res.path_length >= 0.0 and math.isfinite(res.path_length), "path_length invalid")
    try:
        env.step(Action.MOVE_FORWARD)
    except CognavError:
        pass
    else:
        raise EnvCheckError("step() after the episode ended must raise CognavError")

    second = _run(env, episode, actions)
    res2 = env.result()
    _require(len(first) == len(second), "the same episode and actions gave episodes of two lengths")
    for i, (a, b) in enumerate(zip(first, second, strict=True)):
        _require(_same(a, b), f"not deterministic: observation {i} differs on a second reset")
    _require(res == res2, "not deterministic: result() differs on a second run")

    env.reset(episode)
    turns = 0
    while not env.done:
        env.step(Action.TURN_LEFT)
        turns += 1
        _require(turns <= env.max_steps, "the step budget does not end the episode")
    _require(turns == env.max_steps, f"episode ended after {turns} of {env.max_steps} steps")
    _require(not env.result().success, "an episode that never called STOP cannot succeed")
