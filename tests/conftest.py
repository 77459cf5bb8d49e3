"""Shared test helpers and fixtures.

Helpers used at import time (module-level constants) are plain functions and values; test
modules import them with ``from conftest import …`` (pytest puts ``tests/`` on ``sys.path``).

- :func:`box_points`, :func:`table_points`: point clouds of boxes and tables, every 2.5 cm;
  :func:`rect_cells`: the cells of a grid inside a rectangle.
- The hand-made T map (``T_*``): a T of 1 m corridors — the bar along x
  over [0.5, 5.5] at y in [3, 4], the stem along y over [0.5, 4] at x in [2.5, 3.5] — a
  frontier closing the bar's west end, a chair beyond its east end and a desk (related to
  chairs) beyond the stem's south end.
- :func:`no_proxy`: a fixture clearing proxy and OpenAI environment variables, so that
  requests to a :class:`~cognav.testing.fake_openai_server.FakeOpenAIServer` on localhost
  go straight to it and no user setting leaks into a client.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from cognav.core.frames import GridFrame
from cognav.core.types import Pose

Corner = tuple[float, float, float]
Points = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]

# ------------------------------------------------------------------------------ point clouds


def box_points(lo: Corner, hi: Corner, *, bottom: bool = True) -> Points:
    """Points (N, 3) m on the faces of the box ``lo``..``hi``, every 2.5 cm: the top, the
    four sides and, unless ``bottom`` is False (what a camera above the floor can see), the
    bottom."""
    s = 0.025
    xs = np.arange(lo[0], hi[0] + 1e-9, s)
    ys = np.arange(lo[1], hi[1] + 1e-9, s)
    zs = np.arange(lo[2], hi[2] + 1e-9, s)
    faces = []
    gx, gy = np.meshgrid(xs, ys)
    for z in (lo[2], hi[2]) if bottom else (hi[2],):
        faces.append(np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], 1))
    gy2, gz = np.meshgrid(ys, zs)
    for x in (lo[0], hi[0]):
        faces.append(np.stack([np.full(gy2.size, x), gy2.ravel(), gz.ravel()], 1))
    gx2, gz2 = np.meshgrid(xs, zs)
    for y in (lo[1], hi[1]):
        faces.append(np.stack([gx2.ravel(), np.full(gx2.size, y), gz2.ravel()], 1))
    return np.concatenate(faces)


def table_points(lo: Corner, hi: Corner) -> Points:
    """A table: a 5 cm top ending at ``hi[2]`` and four 5 cm legs down to ``lo[2]``."""
    top = box_points((lo[0], lo[1], hi[2] - 0.05), hi)
    legs = [
        box_points((x, y, lo[2]), (x + 0.05, y + 0.05, hi[2] - 0.05))
        for x in (lo[0], hi[0] - 0.05)
        for y in (lo[1], hi[1] - 0.05)
    ]
    return np.concatenate([top, *legs])


def rect_cells(frame: GridFrame, x0: float, x1: float, y0: float, y1: float) -> Mask:
    """Cells of ``frame`` whose centres lie in [x0, x1] x [y0, y1] (m)."""
    xs, ys = frame.cells_to_world(np.arange(frame.shape[1]), np.arange(frame.shape[0]))
    rows = (ys >= y0) & (ys <= y1)
    cols = (xs >= x0) & (xs <= x1)
    return np.asarray(rows[:, None] & cols[None, :], dtype=np.bool_)


# -------------------------------------------------------------------------- the T map

T_FRAME = GridFrame(0.0, 0.0, 0.05, (140, 140))
#: At the west (frontier) end, 4.8 m from the chair.
T_FAR = Pose(1.0, 3.5, 0.0)
#: 1.3 m from the chair.
T_NEAR = Pose(4.5, 3.5, 0.0)


T_TRAVERSABLE = rect_cells(T_FRAME, 0.5, 5.5, 3.0, 4.0) | rect_cells(T_FRAME, 2.5, 3.5, 0.5, 4.0)
#: (rows, cols) of the frontier at the bar's west end.
T_FRONTIER = np.nonzero(rect_cells(T_FRAME, 0.3, 0.45, 3.0, 4.0))
T_CHAIR = box_points((5.6, 3.3, 0.0), (6.0, 3.7, 0.9))
T_DESK = box_points((2.6, 0.05, 0.0), (3.4, 0.4, 0.75))


# ---------------------------------------------------------------------------- fixtures

_PROXY_AND_OPENAI_ENV = (
    "HTTP_PROXY",
    "HTTPS_PROXY",
    "ALL_PROXY",
    "http_proxy",
    "https_proxy",
    "all_proxy",
    "OPENAI_API_KEY",
    "OPENAI_BASE_URL",
)


@pytest.fixture
def no_proxy(monkeypatch: pytest.MonkeyPatch) -> None:
    """No proxy (requests to localhost go straight to the fake server) and no
    ``OPENAI_API_KEY`` / ``OPENAI_BASE_URL`` from the user's environment."""
    for name in _PROXY_AND_OPENAI_ENV:
        monkeypatch.delenv(name, raising=False)


class AlwaysDetects:
    """A detector with one confident detection of ``label`` in the middle of every frame
    (160x120 cameras: rows 45-75, columns 70-90)."""

    def __init__(self, label: str) -> None:
        self.label = label

    def reset(self, *args: object, **kwargs: object) -> None:
        return None

    def detect(self, obs: object) -> list[object]:
        from cognav.core.types import Detection

        depth = obs.depth  # type: ignore[attr-defined]
        mask = np.zeros(depth.shape, dtype=np.bool_)
        mask[45:75, 70:90] = True
        return [Detection(mask, self.label, 0.95)]


def agent_seeing_target(**fields: object) -> tuple[object, int]:
    """A CogNav agent (``initial_spin`` off, plus ``fields``) on generated house 3 after
    three steps of :class:`AlwaysDetects` seeing the episode's target at a 160x120 camera;
    the agent and the id of the instance it mapped."""
    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.agents.specs import BuildContext, spec_from_mapping
    from cognav.core.types import Camera, EpisodeInfo
    from cognav.scenes.procedural import generate_house
    from cognav.sim.env import SimConfig, Simulator
    from cognav.sim.episodes import sample_episodes

    sim = Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))
    agent = spec_from_mapping({"agent": "cognav", "initial_spin": False, **fields}).build(
        BuildContext(0, sim)
    )
    assert isinstance(agent, CogNavAgent)
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    agent.detector = AlwaysDetects(ep.object_category)  # type: ignore[assignment]
    for _ in range(3):
        obs = sim.step(agent.act(obs))
    found = agent.map.instances_of(ep.object_category)
    assert found
    return agent, found[0].id


def agent_after_steps(steps: int, **fields: object) -> object:
    """A CogNav agent (with ``fields``) on generated house 3 at a 160x120 camera, ``steps``
    steps into the first sampled episode with its own simulated detector."""
    from cognav.agents.cognav_agent import CogNavAgent
    from cognav.agents.specs import BuildContext, spec_from_mapping
    from cognav.core.types import Camera, EpisodeInfo
    from cognav.scenes.procedural import generate_house
    from cognav.sim.env import SimConfig, Simulator
    from cognav.sim.episodes import sample_episodes

    sim = Simulator(generate_house(3, n_rooms=3), SimConfig(camera=Camera(width=160, height=120)))
    agent = spec_from_mapping({"agent": "cognav", **fields}).build(BuildContext(0, sim))
    assert isinstance(agent, CogNavAgent)
    ep = sample_episodes(sim.scene, 1, seed=0)[0]
    obs = sim.reset(ep)
    agent.reset(EpisodeInfo(ep.episode_id, ep.scene_id, ep.object_category))
    for _ in range(steps):
        obs = sim.step(agent.act(obs))
    return agent
