# Look closer at a glimpse of the target (policy.search.glimpse): a target detection scored
# from glimpse_score (0.5) up to the map's min_score (0.8) draws Broad Search to the
# landmark nearest it while no candidate is mapped. On the headline's episodes that both
# agents solve, CogNav first had the target in view at step 54 and its first candidate at
# step 90. Same 50 training episodes as configs/ablation_stop.yaml, whose
# cognav-commit-stop-prog row is this row with the switch off (the defaults).
#
#   cognav eval --config configs/ablation_glimpse.yaml --workers 2 --out runs/ablation_glimpse
name: ablation_glimpse
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-glimpse, agent: cognav, engine: evidence, policy: {search: {glimpse: true}}}
