# fbe's score threshold swept again after its min_frontier_cells moved to 20
# (configs/sweep_fbe_search.yaml), since the two may interact; the 0.8 row is fbe-d1.0-c20
# of that file. Same 50 training episodes. The perfect-label row gives the detector's
# calibration figure (a) for the new default.
#
#   cognav eval --config configs/sweep_fbe_c20.yaml --workers 2 --out runs/sweep_fbe_c20
name: sweep_fbe_c20
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-gt, agent: fbe, detector: {kind: gt}, min_frontier_cells: 20}
  - {name: fbe-t0.7, agent: fbe, score_threshold: 0.7, min_frontier_cells: 20}
  - {name: fbe-t0.85, agent: fbe, score_threshold: 0.85, min_frontier_cells: 20}
  - {name: fbe-t0.9, agent: fbe, score_threshold: 0.9, min_frontier_cells: 20}
  - {name: fbe-t0.95, agent: fbe, score_threshold: 0.95, min_frontier_cells: 20}
