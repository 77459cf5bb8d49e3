# Session 13: the CogNav thresholds that no sweep had chosen (README, "Tuning on the
# training houses"), one at a time, each a step down and a step up from its default, on
# the 50 training episodes (sample:2, seed 1). The defaults' row is cognav-close0.5-giveup1
# of configs/sweep_rest12b.yaml. Rule: SR, then SPL; a tie stays with the default.
#
#   policy.search.commit_progress_m (0.5): a kept goal the agent got no nearer than this
#       along the landmark graph in commit_patience decisions is given up;
#   policy.room_min_probability (0.25): a room type is "likely" for the target above this;
#   cognav.min_frontier_distance (1.0): the fallback frontier goal is at least this far;
#   cognav.max_unreachable (2): unreachable plans in a row before a new decision;
#   map.landmarks.explored_m (0.75, the paper's epsilon): a landmark the agent passed within
#       this distance is explored.
#
#   cognav eval --config configs/sweep_rest13.yaml --workers 2 --out runs/sweep_rest13
name: sweep_rest13
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-progress0.25, agent: cognav, engine: evidence, policy: {search: {commit_progress_m: 0.25}}}
  - {name: cognav-progress1.0, agent: cognav, engine: evidence, policy: {search: {commit_progress_m: 1.0}}}
  - {name: cognav-roommin0.1, agent: cognav, engine: evidence, policy: {room_min_probability: 0.1}}
  - {name: cognav-roommin0.4, agent: cognav, engine: evidence, policy: {room_min_probability: 0.4}}
  - {name: cognav-frontier0.5, agent: cognav, engine: evidence, min_frontier_distance: 0.5}
  - {name: cognav-frontier1.5, agent: cognav, engine: evidence, min_frontier_distance: 1.5}
  - {name: cognav-unreach1, agent: cognav, engine: evidence, max_unreachable: 1}
  - {name: cognav-unreach4, agent: cognav, engine: evidence, max_unreachable: 4}
  - {name: cognav-eps0.5, agent: cognav, engine: evidence, map: {landmarks: {explored_m: 0.5}}}
  - {name: cognav-eps1.0, agent: cognav, engine: evidence, map: {landmarks: {explored_m: 1.0}}}
