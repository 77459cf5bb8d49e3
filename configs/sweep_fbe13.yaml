# Session 13: fbe's score threshold again, after its planner lost its safety margin
# (configs/sweep_margin.yaml), so that the two are tuned together: a step either side of
# 0.8, and SemExp's 0.9, on the 50 training episodes (sample:2, seed 1). The default's row
# is fbe-0.8-margin0 of configs/sweep_margin.yaml. Rule: SR, then SPL.
#
# Result: fbe keeps 0.8 and 10 cells (0.7 54.0 / 27.1, 0.8 62.0 / 28.5, 0.85 62.0 / 27.7,
# 0.9 62.0 / 26.5, 20 cells 56.0 / 26.8).
#
#   cognav eval --config configs/sweep_fbe13.yaml --workers 2 --out runs/sweep_fbe13
name: sweep_fbe13
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-0.7, agent: fbe, score_threshold: 0.7}
  - {name: fbe-0.85, agent: fbe, score_threshold: 0.85}
  - {name: fbe-0.9, agent: fbe, score_threshold: 0.9}
  - {name: fbe-0.8-cells20, agent: fbe, score_threshold: 0.8, min_frontier_cells: 20}
