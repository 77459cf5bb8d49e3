# Session 25: Broad Search counting the turn to a landmark at half the step's worth
# (policy.search.turn_m_per_rad 0.24; 0.48 tied in configs/sweep_turn24b.yaml, +8 -9 and
# with perfect labels +7 -7), with the map from every second pixel (the default since
# configs/sweep_stride25.yaml, whose cognav-s2 and cognav-gt-s2 rows are the baseline).
# Result (SR / SPL %): 78.0 / 34.5 against 77.0 / 34.5 (+5 -3); perfect labels 86.0 / 43.4
# against 88.5 / 44.0 (+3 -8, toilets 35 -> 31 of 47, never detected 14 -> 20). Off.
#
#   cognav eval --config configs/sweep_turn25.yaml --workers 2 --out runs/sweep_turn25
name: sweep_turn25
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-tb24, agent: cognav, engine: evidence, policy: {search: {turn_m_per_rad: 0.24}}}
  - {name: cognav-gt-tb24, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {turn_m_per_rad: 0.24}}}
