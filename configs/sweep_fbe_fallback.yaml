# fbe with fallback frontiers (fbe.fallback_frontiers): when no frontier cluster of
# min_frontier_cells qualifies, go to the nearest smaller one, then to the nearest at any
# distance, rather than turn in place. Session 11 traced fbe's "stuck" episodes at 20
# frontier cells (10-12 per headline row): after the first look-around no cluster of 20
# cells was left, and fbe turned in place from step 12 to 500 (Merom 0001, Pinesdale 0003,
# Allensville 0003). Both frontier sizes and both thresholds, on the same 50 training
# episodes as configs/sweep_fbe_search.yaml and configs/sweep_fbe_c20.yaml (whose rows
# without the fallback are the comparison).
#
#   cognav eval --config configs/sweep_fbe_fallback.yaml --workers 2 --out runs/sweep_fbe_fallback
name: sweep_fbe_fallback
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-c20-fb, agent: fbe, score_threshold: 0.8, fallback_frontiers: true}
  - {name: fbe-c10-fb, agent: fbe, score_threshold: 0.8, min_frontier_cells: 10, fallback_frontiers: true}
  - {name: fbe-0.9-c20-fb, agent: fbe, score_threshold: 0.9, fallback_frontiers: true}
  - {name: fbe-0.9-c10-fb, agent: fbe, score_threshold: 0.9, min_frontier_cells: 10, fallback_frontiers: true}
  - {name: fbe-gt-c20-fb, agent: fbe, detector: {kind: gt}, fallback_frontiers: true}
  - {name: fbe-gt-c10-fb, agent: fbe, detector: {kind: gt}, min_frontier_cells: 10, fallback_frontiers: true}
