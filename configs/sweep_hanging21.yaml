# Session 21: detections that hang on a wall (policy.hanging_share, off before this session).
# The failure analysis of the 200 training episodes (noisy detector, the defaults) found 26
# wrong-object stops; in 21 of them the target-labelled detections of the last steps lay on
# wall or floor structure (the detector's surface hallucinations), not on any object. A
# chair, sofa, bed, toilet or plant rests on the floor or on furniture: beneath its lower
# edge the depth image shows the floor in front of it, or what hides its base. Beneath a
# patch of wall, the wall goes on straight down. With hanging_share S, the map judges each
# target detection's lower edge (cognav.mapping.support) and an instance with at least 2
# judged detections, S or more of them hanging, is no candidate.
# The rows without hanging_share are the defaults' rows cognav-md2 and cognav-gt-md2 of
# configs/sweep_margin_detour19.yaml (same episodes, same code paths with the option off).
#
#   cognav eval --config configs/sweep_hanging21.yaml --workers 2 --out runs/sweep_hanging21
name: sweep_hanging21
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-hang0.5, agent: cognav, engine: evidence, policy: {hanging_share: 0.5}}
  - {name: cognav-hang0.8, agent: cognav, engine: evidence, policy: {hanging_share: 0.8}}
  - {name: cognav-gt-hang0.5, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {hanging_share: 0.5}}
