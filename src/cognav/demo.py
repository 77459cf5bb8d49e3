"""``cognav demo``: one command that shows the whole loop on a bundled generated house.

It generates the house (procedural seed :data:`DEMO_HOUSE_SEED`, so every machine gets the
same one), samples episodes, runs the agent through :mod:`cognav.eval.runner`, and writes
pictures and traces: the top-down map with each episode's path, first-person RGB/depth
frames, and for CogNav the final cognitive map and the decision trace (states, landmarks,
prompts and answers per decision).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any

from cognav.agents.base import Mapped, Traced
from cognav.agents.specs import BuildContext, spec_from_mapping
from cognav.core.errors import CognavError
from cognav.core.redact import redact
from cognav.eval.episode import run_episode
from cognav.eval.results import RESULTS_FILE, SUMMARY_FILE, summarize
from cognav.eval.runner import make_output_dir
from cognav.report.maps import save_frame, save_picture, save_scene_map
from cognav.scenes.procedural import generate_house
from cognav.sim.env import Simulator
from cognav.sim.episodes import sample_episodes, write_episodes
from cognav.sim.render import Frame

DEMO_HOUSE_SEED = 7


def run_demo(
    out: Path,
    variant: Mapping[str, Any] | None = None,
    episodes: int = 3,
    seed: int = 0,
) -> dict[str, Path]:
    """Run the demo into ``out`` and return the paths it wrote, by name.

    ``variant``: the agent's spec as a mapping (``{"agent": "fbe", "score_threshold": 0.9}``;
    default CogNav with its defaults), validated like a suite's variant.

    Raises:
        CognavError: an unknown agent or bad setting, ``episodes`` < 1, an LLM/VLM that
            cannot work here (:mod:`cognav.reasoning.llm.preflight`), or an ``out`` that
            cannot be written — all before any episode runs.
    """
    spec = spec_from_mapping(variant or {"agent": "cognav"})
    agent = spec.label
    if episodes < 1:
        raise CognavError(f"--episodes {episodes}: must be >= 1")
    spec.check_setup()
    make_output_dir(out)
    scene = generate_house(DEMO_HOUSE_SEED)
    eps = sample_episodes(scene, episodes, seed=seed)
    write_episodes(out / "episodes.json.gz", eps, {scene.name: scene})
    sim = Simulator(scene)
    outputs: dict[str, Path] = {"episodes": out / "episodes.json.gz"}
    records: list[dict[str, Any]] = []
    results = out / RESULTS_FILE
    results.unlink(missing_ok=True)
    for i, ep in enumerate(eps):
        first: list[Frame] = []

        def grab(_env: object, first: list[Frame] = first) -> None:
            if not first:
                first.append(sim.render_frame())

        the_agent = spec.build(BuildContext(seed=seed, truth=sim))
        run = run_episode(sim, the_agent, ep, agent, seed, on_step=grab)
        records.append(asdict(run.record))
        with results.open("a") as f:
            f.write(json.dumps(asdict(run.record), sort_keys=True) + "\n")
        tag = f"episode{i}"
        verdict = "success" if run.record.success else "failure"
        outputs[f"{tag}_map"] = save_scene_map(
            scene,
            out / f"{tag}_map.png",
            path=run.path,
            goal_category=ep.object_category,
            title=f"{agent}: find a {ep.object_category} — {verdict}, SPL {run.record.spl:.2f}, "
            f"{run.record.steps} steps",
        )
        end = sim.render_frame()
        outputs[f"{tag}_start_frame"] = save_frame(
            first[0].rgb, first[0].depth, out / f"{tag}_start.png"
        )
        outputs[f"{tag}_end_frame"] = save_frame(end.rgb, end.depth, out / f"{tag}_end.png")
        if isinstance(the_agent, Traced):
            path = out / f"{tag}_trace.json"
            doc = redact(json.loads(json.dumps(the_agent.trace(), default=str)))
            path.write_text(json.dumps(doc, indent=1) + "\n")
            outputs[f"{tag}_trace"] = path
        if isinstance(the_agent, Mapped):
            picture = the_agent.map_picture(run.path, target_px=900)
            outputs[f"{tag}_agent_map"] = save_picture(picture, out / f"{tag}_agent_map.png")
    summary = summarize(records, agent)
    (out / SUMMARY_FILE).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    outputs["results"] = results
    outputs["summary"] = out / SUMMARY_FILE
    return outputs
