# policy.search.nearest_frontier (session 12): Broad Search goes to the frontier landmark
# with the shortest path, explored or not (by default unexplored landmarks come first). With
# perfect labels Broad Search alone (BS+OT) found 3 targets fewer than fbe on these 50
# training episodes. The defaults' rows: cognav-close0.5-giveup1 of configs/sweep_rest12b.yaml
# (noisy) and the gt rows below without the switch.
#
#   cognav eval --config configs/ablation_nearest.yaml --workers 2 --out runs/ablation_nearest
name: ablation_nearest
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-nearest, agent: cognav, engine: evidence, policy: {search: {nearest_frontier: true}}}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}}
  - {name: cognav-gt-nearest, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {nearest_frontier: true}}}
