# The planner's progress watchdog (planner.progress_window): an approach that has not got
# 0.5 m closer to its goal for that many steps is reported stalled, and both agents then
# stop if they stand within stall_stop_m of the object, else give the goal up (CogNav:
# it counts towards policy.give_up_after). The failure analysis of the headline found
# CogNav agents approaching one instance for 200-400 steps while the route kept changing.
# Same episodes as configs/sweep_fbe2.yaml and configs/ablation_robust.yaml (the 25 Gibson
# training houses, two episodes each, seed 1); fbe-t0.8 of configs/sweep_fbe2.yaml is fbe's
# watchdog-off row, `cognav` (the defaults) CogNav's. Both agents get the same windows.
#
#   cognav eval --config configs/ablation_progress.yaml --workers 2 --out runs/ablation_progress
name: ablation_progress
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-prog60, agent: cognav, engine: evidence, planner: {progress_window: 60}}
  - {name: fbe-prog60, agent: fbe, score_threshold: 0.8, planner: {progress_window: 60}}
  - {name: cognav-prog120, agent: cognav, engine: evidence, planner: {progress_window: 120}}
  - {name: fbe-prog120, agent: fbe, score_threshold: 0.8, planner: {progress_window: 120}}
  - {name: cognav, agent: cognav, engine: evidence}
