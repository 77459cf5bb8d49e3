# CogNav's search parameters, swept on the 25 Gibson training houses (two episodes each,
# seed 1: the episodes of configs/sweep_thresholds.yaml, not the comparison's), under the
# defaults of session 10 (side views 2). The defaults' row is cognav-side2 of
# configs/ablation_side_views.yaml (distance_weight 0.15, decide_every 10). The winner is
# the highest SR, then SPL, and becomes the default. The rows name every value they were
# run with (distance_weight was 0.15 by default when rounds 1 and 2 ran).
#
#   distance_weight: the cost per metre of path against a landmark's search score (Broad
#     and Contextual Search, and Contextual Search against a frontier);
#   decide_every: steps between two decisions (arrival and dead goals decide at once too).
#
#   cognav eval --config configs/sweep_search.yaml --workers 2 --out runs/sweep_search
name: sweep_search
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-w0.05, agent: cognav, engine: evidence, policy: {distance_weight: 0.05}}
  - {name: cognav-w0.3, agent: cognav, engine: evidence, policy: {distance_weight: 0.3}}
  - {name: cognav-k5, agent: cognav, engine: evidence, policy: {distance_weight: 0.15, decide_every: 5}}
  - {name: cognav-k20, agent: cognav, engine: evidence, policy: {distance_weight: 0.15, decide_every: 20}}
  # round 2: past the winner of round 1 (0.3), and with the other parameter's runner-up
  - {name: cognav-w0.5, agent: cognav, engine: evidence, policy: {distance_weight: 0.5}}
  - {name: cognav-w0.3-k20, agent: cognav, engine: evidence, policy: {distance_weight: 0.3, decide_every: 20}}
  # round 3: the frontier cluster size fbe's sweep moved (configs/sweep_fbe_search.yaml)
  - {name: cognav-w0.3-f20, agent: cognav, engine: evidence, map: {frontier_min_cells: 20}}
