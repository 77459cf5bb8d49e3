# CogNav's (evidence engine) thresholds, chosen by a sweep on the 25 Gibson training houses
# (one episode per house, seed 1, as configs/sweep_fbe.yaml), one at a time around the
# defaults: the detection score below which detections are not mapped
# (map.instances.min_score; fbe's own threshold won at 0.9), made stricter (wrong stops were
# most of CogNav's failures under the calibrated detector). The winner is the default. On a
# 2-core machine the sweep is kept to this one threshold; policy.confirm_detections = 6
# gave the defaults' results on the first 11 of these episodes, and policy.confirm_share is
# the next to add.
#
#   cognav eval --config configs/sweep_cognav.yaml --workers 2 --out runs/sweep_cognav
#
# Measured with the detector's calibration step C (before commit c7b90f1, README
# *Tuning on the training houses*); today's defaults (step E) give other figures: the
# re-sweep after step E is configs/sweep_noisy2.yaml.
name: sweep_cognav
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
variants:
  - {name: defaults, agent: cognav}
  - {name: min_score-0.7, agent: cognav, map: {instances: {min_score: 0.7}}}
  - {name: min_score-0.9, agent: cognav, map: {instances: {min_score: 0.9}}}
