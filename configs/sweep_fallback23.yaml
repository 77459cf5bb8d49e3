# Session 23: CogNav's fallback goal among frontier clusters of any size
# (cognav.fallback_frontiers, new), as fbe's fallback_frontiers has it, when the map's kept
# clusters (map.frontier_min_cells, 10) give no goal. A failure analysis of the training
# houses found CogNav turning in place for 463 steps in a room whose only way out the map
# showed as a frontier of a few cells (Newfields 0002, sofa, both detectors). The rows
# without it are the cognav row of runs/base23 (the defaults of commit 15e50a4, the same
# lines as cognav-ms0.7 of configs/sweep_min_score22.yaml) and cognav-gt-cd3 of
# configs/sweep_body22.yaml (ground-truth detections score 1.0, so min_score does not
# matter; confirm_detections 3 changed no episode there).
#
#   cognav eval --config configs/sweep_fallback23.yaml --workers 2 --out runs/sweep_fallback23
name: sweep_fallback23
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-fb, agent: cognav, engine: evidence}
  - {name: cognav-gt-fb, agent: cognav, engine: evidence, detector: {kind: gt}}
