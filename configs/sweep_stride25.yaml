# Session 25: the occupancy map from every second pixel in both directions
# (map.occupancy.stride 2 for CogNav, occupancy.stride 2 for fbe; 1 before, every pixel).
# The Habitat camera (640 x 480, 79 deg wide) samples at most 0.15 deg a pixel: at stride
# 2 the rays lie at most 2.6 cm apart at the 5 m where free space ends, under the map's
# 5 cm cells, so the map loses little; the occupancy update costs a quarter of the pixels.
# Rows against the defaults: cognav-fb and cognav-gt-fb of configs/sweep_fallback23.yaml
# and fbe-0.9-tn48 of configs/sweep_fbe_turn24.yaml (the same code at stride 1).
# Result (SR / SPL %): CogNav 77.0 / 34.5 against 76.5 / 34.1 (+6 -5), perfect labels
# 88.5 / 44.0 against 88.5 / 43.2 (+7 -7), the occupancy update 2.4 -> 1.0 ms a step;
# fbe at 0.9 66.0 / 27.2 against 71.5 / 28.8 (+2 -13). Stride 2 is CogNav's default since session
# 25 (its cognitive map's); fbe keeps stride 1 (README, *Every second pixel for CogNav's map*).
#
#   cognav eval --config configs/sweep_stride25.yaml --workers 2 --out runs/sweep_stride25
name: sweep_stride25
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-s2, agent: cognav, engine: evidence, map: {occupancy: {stride: 2}}}
  - {name: fbe-0.9-s2, agent: fbe, score_threshold: 0.9, occupancy: {stride: 2}}
  - {name: cognav-gt-s2, agent: cognav, engine: evidence, detector: {kind: gt}, map: {occupancy: {stride: 2}}}
