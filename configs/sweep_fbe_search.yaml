# fbe's search parameters, swept as CogNav's were (configs/sweep_search.yaml): the same 50
# training episodes (the 25 Gibson houses, two episodes each, seed 1). fbe runs at its swept
# score threshold 0.8. min_frontier_distance: frontiers nearer than this (m) are skipped;
# min_frontier_cells: smaller frontier clusters are ignored. The winner is the highest SR,
# then SPL, and becomes the default.
#
#   cognav eval --config configs/sweep_fbe_search.yaml --workers 2 --out runs/sweep_fbe_search
name: sweep_fbe_search
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-d1.0-c10, agent: fbe}
  - {name: fbe-d0.5-c10, agent: fbe, min_frontier_distance: 0.5}
  - {name: fbe-d2.0-c10, agent: fbe, min_frontier_distance: 2.0}
  - {name: fbe-d1.0-c5, agent: fbe, min_frontier_cells: 5}
  - {name: fbe-d1.0-c20, agent: fbe, min_frontier_cells: 20}
  # round 2: past the winner of round 1 (20 cells)
  - {name: fbe-d1.0-c30, agent: fbe, min_frontier_cells: 30}
  - {name: fbe-d1.0-c40, agent: fbe, min_frontier_cells: 40}
