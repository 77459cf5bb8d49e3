# Session 23: the two search switches that gained with the noisy detector in session 20
# (configs/ablation_search20.yaml and ablation_search20b.yaml: context_once +5 -1, with
# room_order +9 -4) and lost with perfect labels (context_once +0 -4), measured again on
# the defaults of this session (the planner's fix and min_score 0.7 of session 22, the
# fallback among small frontiers of session 23). The rows without them are cognav-fb and
# cognav-gt-fb of configs/sweep_fallback23.yaml.
#
#   cognav eval --config configs/sweep_search23.yaml --workers 2 --out runs/sweep_search23
name: sweep_search23
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-co-ro, agent: cognav, engine: evidence, policy: {search: {context_once: true, room_order: true}}}
  - {name: cognav-gt-co-ro, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {context_once: true, room_order: true}}}
