"""``cognav demo``: one command that shows the whole loop on a bundled generated house.

It generates the house (procedural seed :data:`DEMO_HOUSE_SEED`, so every machine gets the
same one), samples episodes, runs the agent through :mod:`cognav.eval.runner`, and writes
pictures: the top-down map with each episode's path and first-person RGB/depth frames.
"""

from __future__ import annotations

from pathlib import Path

from cognav.agents.registry import make_agent
from cognav.eval.runner import RESULTS_FILE, SUMMARY_FILE, run_episode, summarize
from cognav.report.maps import save_frame, save_scene_map
from cognav.scenes.procedural import generate_house
from cognav.sim.env import Simulator
from cognav.sim.episodes import sample_episodes, write_episodes
from cognav.sim.render import Frame

DEMO_HOUSE_SEED = 7


def run_demo(out: Path, agent: str = "oracle", episodes: int = 3, seed: int = 0) -> dict[str, Path]:
    """Run the demo into ``out`` and return the paths it wrote, by name."""
    import json
    from dataclasses import asdict

    out.mkdir(parents=True, exist_ok=True)
    scene = generate_house(DEMO_HOUSE_SEED)
    eps = sample_episodes(scene, episodes, seed=seed)
    write_episodes(out / "episodes.json.gz", eps, {scene.name: scene})
    sim = Simulator(scene)
    outputs: dict[str, Path] = {"episodes": out / "episodes.json.gz"}
    records = []
    results = out / RESULTS_FILE
    results.unlink(missing_ok=True)
    for i, ep in enumerate(eps):
        first: list[Frame] = []

        def grab(s: Simulator, first: list[Frame] = first) -> None:
            if not first:
                first.append(s.render_frame())

        run = run_episode(sim, make_agent(agent, sim, seed), ep, agent, seed, on_step=grab)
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
        start = first[0]
        end = sim.render_frame()
        outputs[f"{tag}_start_frame"] = save_frame(start.rgb, start.depth, out / f"{tag}_start.png")
        outputs[f"{tag}_end_frame"] = save_frame(end.rgb, end.depth, out / f"{tag}_end.png")
    summary = summarize(records, agent)
    (out / SUMMARY_FILE).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    outputs["results"] = results
    outputs["summary"] = out / SUMMARY_FILE
    return outputs
