# Session 19: configs/gibson_main.yaml's CogNav and fbe rows with the planner settings they
# had before session 19 (CogNav: the margin never dropped; fbe: no margin). It gives
# session 16's headline lines again, to the last digit, and the episode-by-episode
# comparison in the README's headline section.
#
#   cognav eval --config configs/headline_before19.yaml --workers 2 --out runs/headline_before19
name: headline_before19
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:4
seed: 0
workers: 2
variants:
  - {name: cognav-before, agent: cognav, engine: evidence, planner: {safety_margin: 0.05, margin_detour_m: null}}
  - {name: cognav-gt-before, agent: cognav, engine: evidence, detector: {kind: gt}, max_episodes: 50, planner: {safety_margin: 0.05, margin_detour_m: null}}
  - {name: fbe-0.8-before, agent: fbe, score_threshold: 0.8, planner: {safety_margin: 0.0, margin_detour_m: null}}
  - {name: fbe-0.9-before, agent: fbe, score_threshold: 0.9, planner: {safety_margin: 0.0, margin_detour_m: null}}
  - {name: fbe-gt-before, agent: fbe, detector: {kind: gt}, planner: {safety_margin: 0.0, margin_detour_m: null}}
