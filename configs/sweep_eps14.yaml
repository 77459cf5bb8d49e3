# map.landmarks.explored_m (ε, the paper's 0.75 m) swept again under cognav.frontier_goals
# (session 14): the agent now stops on a Broad Search goal's frontier rather than at its
# landmark, so whether it passes within ε of the landmarks changes. The same 200 training
# episodes as configs/ablation_frontier_goals.yaml, whose cognav-on and cognav-gt-on rows are
# the 0.75 m rows.
#
#   cognav eval --config configs/sweep_eps14.yaml --workers 2 --out runs/sweep_eps14
name: sweep_eps14
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-eps0.5, agent: cognav, engine: evidence, map: {landmarks: {explored_m: 0.5}}}
  - {name: cognav-eps1.0, agent: cognav, engine: evidence, map: {landmarks: {explored_m: 1.0}}}
  - {name: cognav-gt-eps1.0, agent: cognav, engine: evidence, detector: {kind: gt}, map: {landmarks: {explored_m: 1.0}}}
