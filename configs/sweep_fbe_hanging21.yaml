# Session 21: the baseline gets the same judgement as CogNav's policy.hanging_share:
# fbe.reject_hanging ignores a target detection (of a category that rests on the floor or on
# furniture) when the surface it lies on goes on straight down beneath it
# (cognav.mapping.support), per frame since fbe keeps no instances. Swept with the score
# threshold, since the judgement may move fbe's best threshold. The row at 0.8 without it is
# fbe-m05 of configs/sweep_margin_detour19.yaml (the tuned defaults, same episodes).
#
#   cognav eval --config configs/sweep_fbe_hanging21.yaml --workers 2 --out runs/sweep_fbe_hanging21
name: sweep_fbe_hanging21
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: fbe-rh0.7, agent: fbe, score_threshold: 0.7, reject_hanging: true}
  - {name: fbe-rh0.8, agent: fbe, reject_hanging: true}
  - {name: fbe-rh0.9, agent: fbe, score_threshold: 0.9, reject_hanging: true}
  - {name: fbe-0.9, agent: fbe, score_threshold: 0.9}
  # the first four rows showed 0.9 ahead of 0.8 with and without the judgement: the two
  # thresholds beside 0.9 as well
  - {name: fbe-rh0.85, agent: fbe, score_threshold: 0.85, reject_hanging: true}
  - {name: fbe-rh0.95, agent: fbe, score_threshold: 0.95, reject_hanging: true}
