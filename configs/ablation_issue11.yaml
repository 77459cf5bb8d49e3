# Issue 11's changes, each switched off alone from the defaults, on the same episodes: the
# 25 Gibson training houses, one episode each, seed 1 (the sweeps' episodes, not the
# comparison's).
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/ablation_issue11.yaml --workers 2 --out runs/ablation_issue11
#   cognav report runs/ablation_issue11
#
# height: a target-labelled instance whose mapped points start or end higher than its
#   category can (policy.height_limits) is no candidate;
# stall: the planner reports that it cannot bring the agent closer (planner.stall_window
#   calls within planner.stall_distance); the agent then stops if it stands within
#   stall_stop_m of the target it approaches, else gives the goal up;
# confirm_score: confirmation needs one target detection scored >= 0.9;
# close_look: a candidate with no unexplored view left is approached up close before it is
#   refuted;
# min_score: detections below 0.8 are not mapped (0.7 before).
name: ablation_issue11
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: no-height, agent: cognav, engine: evidence, policy: {height_limits: {}}}
  - {name: no-stall, agent: cognav, engine: evidence, planner: {stall_window: 0}}
  - {name: no-confirm-score, agent: cognav, engine: evidence, policy: {confirm_score: 0.0}}
  - {name: no-close-look, agent: cognav, engine: evidence, policy: {search: {close_look: false}}}
