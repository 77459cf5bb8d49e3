# Round 2 of configs/sweep_confirm.yaml around its winner (policy.confirm_share 0.5:
# 74.0 / 34.0 against the defaults' 72.0 / 33.0). Same 50 training episodes.
#
#   cognav eval --config configs/sweep_confirm2.yaml --workers 2 --out runs/sweep_confirm2
name: sweep_confirm2
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-share0.45, agent: cognav, engine: evidence, policy: {confirm_share: 0.45}}
  - {name: cognav-share0.5-views3, agent: cognav, engine: evidence, policy: {confirm_share: 0.5, confirm_views: 3}}
  - {name: cognav-share0.5-refute0.3, agent: cognav, engine: evidence, policy: {confirm_share: 0.5, refute_share: 0.3}}
