# Session 24: fbe counts the turn to a frontier (fbe.turn_m_per_rad, new), as CogNav's
# Broad Search may (policy.search.turn_m_per_rad, configs/sweep_turn24.yaml): a frontier's
# straight-line distance counts 0.48 m more per radian of the turn to face its anchor (a
# 30 deg turn on the spot takes a step, as a 0.25 m step does). fbe at its tuned threshold
# (0.9); the row without it is fbe-0.9 of the same 200 training episodes, then without it.
# Result: 71.5 / 28.8 against 66.5 / 26.6 (+18 -8); with configs/sweep_fbe_turn24b.yaml
# 0.48 became fbe's default.
#
#   cognav eval --config configs/sweep_fbe_turn24.yaml --workers 2 --out runs/sweep_fbe_turn24
name: sweep_fbe_turn24
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: fbe-0.9, agent: fbe, score_threshold: 0.9, turn_m_per_rad: 0.0}
  - {name: fbe-0.9-tn48, agent: fbe, score_threshold: 0.9, turn_m_per_rad: 0.48}
