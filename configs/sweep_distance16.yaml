# Session 16: policy.distance_weight (the cost per metre of path against a landmark's search
# score, in Contextual Search's ranking and in Contextual against Broad Search) swept again
# on 200 training episodes with the session-16 defaults; 0.3 won configs/sweep_search.yaml
# (0.05, 0.15, 0.3, 0.5) on 50 episodes in session 9. The 0.3 rows are cognav-occ and
# cognav-gt-occ of configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/sweep_distance16.yaml --workers 2 --out runs/sweep_distance16
name: sweep_distance16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-w0.15, agent: cognav, engine: evidence, policy: {distance_weight: 0.15}}
  - {name: cognav-w0.5, agent: cognav, engine: evidence, policy: {distance_weight: 0.5}}
