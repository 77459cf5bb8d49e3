# Session 24: fbe.turn_m_per_rad swept around 0.48 (which won at fbe's threshold 0.9 in
# configs/sweep_fbe_turn24.yaml: 71.5 % against 66.5 % SR, +18 -8), and fbe's thresholds
# 0.8 and 0.95 with it, on the same 200 training episodes.
# Result (SR / SPL %): 0.24 69.5 / 28.6, 0.96 67.0 / 26.8; at 0.48, 0.8 65.0 / 28.6 and 0.95
# 70.0 / 23.8. 0.48 at 0.9 (71.5 / 28.8) wins: fbe's defaults.
#
#   cognav eval --config configs/sweep_fbe_turn24b.yaml --workers 2 --out runs/sweep_fbe_turn24b
name: sweep_fbe_turn24b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: fbe-0.9-tn24, agent: fbe, score_threshold: 0.9, turn_m_per_rad: 0.24}
  - {name: fbe-0.9-tn96, agent: fbe, score_threshold: 0.9, turn_m_per_rad: 0.96}
  - {name: fbe-0.8-tn48, agent: fbe, score_threshold: 0.8, turn_m_per_rad: 0.48}
  - {name: fbe-0.95-tn48, agent: fbe, score_threshold: 0.95, turn_m_per_rad: 0.48}
