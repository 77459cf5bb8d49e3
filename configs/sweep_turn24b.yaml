# Session 24: Broad Search alone counts the turn a landmark asks for
# (policy.search.turn_m_per_rad without turn_in_context), after configs/sweep_turn24.yaml
# (Broad and Contextual Search both counting it) lost with both detectors and the same
# rule won for fbe (configs/sweep_fbe_turn24.yaml). The rows without it are cognav-fb and
# cognav-gt-fb of configs/sweep_fallback23.yaml.
# Result: 76.0 / 34.1 against 76.5 / 34.1 (+8 -9, noisy), 88.5 / 41.9 against 88.5 / 43.2
# (+7 -7, perfect labels): a tie, so it stays off.
#
#   cognav eval --config configs/sweep_turn24b.yaml --workers 2 --out runs/sweep_turn24b
name: sweep_turn24b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-tb48, agent: cognav, engine: evidence, policy: {search: {turn_m_per_rad: 0.48}}}
  - {name: cognav-gt-tb48, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {turn_m_per_rad: 0.48}}}
