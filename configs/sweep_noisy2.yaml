# The thresholds of both agents re-swept after the detector's hallucination scores were
# raised to N(0.78, 0.10) (docs/perception.md, calibration step E): the 25 Gibson training
# houses, one episode each, seed 1 (the sweeps' episodes). fbe at 0.9 and CogNav at
# min_score 0.7 are rows of configs/ablation_verify.yaml (the same episodes).
#
#   cognav eval --config configs/sweep_noisy2.yaml --workers 2 --out runs/sweep_noisy2
name: sweep_noisy2
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
variants:
  - {name: fbe-t0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-t0.95, agent: fbe, score_threshold: 0.95}
  - name: cognav-min0.8-cs0.9
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.8}}
    policy: {confirm_score: 0.9, search: {close_look: true}}
  - name: cognav-min0.85-cs0.9
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.85}}
    policy: {confirm_score: 0.9, search: {close_look: true}}
  - name: cognav-min0.9
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.9}}
    policy: {search: {close_look: true}}
