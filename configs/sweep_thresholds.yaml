# Every detection threshold of both agents swept again under the current agents (the stop in
# view, the progress watchdog, CogNav's kept goals): the sweeps before commit 22f6e24 used the
# old stop region. The 25 Gibson training houses, two episodes each, seed 1 (not the
# comparison's episodes); the winner is the highest SR, then SPL, and becomes the default.
#
#   cognav eval --config configs/sweep_thresholds.yaml --workers 2 --out runs/sweep_thresholds
name: sweep_thresholds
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
  - {name: cognav-m0.8-c0.9, agent: cognav, engine: evidence}
  - {name: cognav-m0.7-c0.9, agent: cognav, engine: evidence, map: {instances: {min_score: 0.7}}}
  - {name: cognav-m0.85-c0.9, agent: cognav, engine: evidence, map: {instances: {min_score: 0.85}}}
  - {name: cognav-m0.8-c0.85, agent: cognav, engine: evidence, policy: {confirm_score: 0.85}}
  - {name: cognav-m0.8-c0.95, agent: cognav, engine: evidence, policy: {confirm_score: 0.95}}
