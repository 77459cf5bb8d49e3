# cognav.face_frontier_m (session 13): on arrival at a Broad or Contextual Search goal, turn
# towards the nearest frontier anchored within this many metres (at most half a turn)
# before deciding again. The headline's Beechwood 0002 (toilet) reached a Contextual Search
# goal 0.5 m from a bathroom's doorway facing away from it, and never saw the toilet. Same
# 50 training episodes; the defaults' rows are cognav-close0.5-giveup1 of
# configs/sweep_rest12b.yaml and cognav-gt of configs/ablation_nearest.yaml.
#
#   cognav eval --config configs/ablation_face_frontier.yaml --workers 2 --out runs/ablation_face_frontier
name: ablation_face_frontier
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-face1.5, agent: cognav, engine: evidence, face_frontier_m: 1.5}
  - {name: cognav-gt-face1.5, agent: cognav, engine: evidence, face_frontier_m: 1.5, detector: {kind: gt}}
