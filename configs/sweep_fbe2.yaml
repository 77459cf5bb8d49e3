# fbe's score threshold swept on twice the episodes of configs/sweep_noisy2.yaml: 25 sweep
# episodes could not rank thresholds one episode apart, and that sweep's winner (0.8) lost
# to 0.9 on the comparison's episodes. The 25 Gibson training houses, two episodes each,
# seed 1 (the episodes of configs/ablation_robust.yaml, not the comparison's); fbe-gt (perfect
# labels) beside them gives calibration figure (a) of docs/perception.md on these episodes.
#
#   cognav eval --config configs/sweep_fbe2.yaml --workers 2 --out runs/sweep_fbe2
name: sweep_fbe2
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-gt, agent: fbe, detector: {kind: gt}}
  - {name: fbe-t0.7, agent: fbe, score_threshold: 0.7}
  - {name: fbe-t0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-t0.85, agent: fbe, score_threshold: 0.85}
  - {name: fbe-t0.9, agent: fbe, score_threshold: 0.9}
  - {name: fbe-t0.95, agent: fbe, score_threshold: 0.95}
