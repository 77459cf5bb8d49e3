# The fbe baseline's score_threshold, chosen by a sweep on the 25 Gibson training houses
# (one episode per house, seed 1: other episodes than the comparison's seed 0). The winner
# (highest SR, then SPL) is FBEConfig.score_threshold's default.
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/sweep_fbe.yaml --workers 2 --out runs/sweep_fbe
#
# Measured with the detector's calibration step C (before commit c7b90f1, README
# *Tuning on the training houses*); today's defaults (step E) give other figures: the
# re-sweep after step E is configs/sweep_noisy2.yaml.
name: sweep_fbe
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
variants:
  - {name: fbe-t0, agent: fbe, score_threshold: 0.0}
  - {name: fbe-t0.5, agent: fbe, score_threshold: 0.5}
  - {name: fbe-t0.7, agent: fbe, score_threshold: 0.7}
  - {name: fbe-t0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-t0.9, agent: fbe, score_threshold: 0.9}
