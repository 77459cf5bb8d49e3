# Stop once the target is in view and near (stop_in_view_m, both agents), and the planner's
# progress watchdog (planner.progress_window), each added on top of the row before.
# The headline's failed CogNav episodes had timeouts with the target confirmed for 100+
# steps, the agent within a metre of it and the planner's stop region (0.25 m from the
# obstacle growth around the object) walled off by what stands around it; and a
# verification up close circling a plant among chairs for 300 steps. A success needs the
# agent within 1 m of the object where it can see it (habitat-lab's view points): 0.75 m
# leaves a quarter of a metre for the map's error (chosen from that definition, not swept).
# Same 50 training episodes as configs/ablation_commit.yaml (the 25 Gibson training houses,
# two each, seed 1); the rows without stop_in_view_m are cognav-commit and cognav there.
#
#   cognav eval --config configs/ablation_stop.yaml --workers 2 --out runs/ablation_stop
name: ablation_stop
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.0}
  - {name: fbe-stop, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.75}
  - {name: fbe-stop-prog, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.75, planner: {progress_window: 60}}
  - {name: cognav-stop, agent: cognav, engine: evidence, stop_in_view_m: 0.75, policy: {search: {commit: false}}}
  - {name: cognav-commit-stop, agent: cognav, engine: evidence, stop_in_view_m: 0.75, policy: {search: {commit: true}}}
  - {name: cognav-commit-stop-prog, agent: cognav, engine: evidence, stop_in_view_m: 0.75, policy: {search: {commit: true}}, planner: {progress_window: 60}}
