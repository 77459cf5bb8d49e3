# Session 22: the map's fusing threshold (map.instances.min_score, 0.8 since
# configs/sweep_thresholds.yaml) swept again. It was tuned before the hanging judgement
# (session 21) took most surface hallucinations out of the candidates; a lower threshold
# maps more weak detections of true targets (a training toilet, Shelbyville 0004, walked
# towards over 3 m with detections at 0.61-0.80 only, never an instance) and, without that
# judgement, more false ones. The 0.8 rows are cognav / cognav-gt-cd3 of
# configs/sweep_body22.yaml (same code, same episodes; confirm_detections 3 changed no
# episode there).
#
#   cognav eval --config configs/sweep_min_score22.yaml --workers 2 --out runs/sweep_min_score22
name: sweep_min_score22
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-ms0.75, agent: cognav, engine: evidence, map: {instances: {min_score: 0.75}}}
  - {name: cognav-ms0.7, agent: cognav, engine: evidence, map: {instances: {min_score: 0.7}}}
