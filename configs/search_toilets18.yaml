# Session 18: whose search reaches the bathroom? CogNav and the tuned fbe on the 200
# training episodes (8 per house, seed 1), each with the calibrated noisy detector and with
# perfect labels; "cognav" is also the defaults row of configs/sweep_verify17.yaml.
#
#   cognav eval --config configs/search_toilets18.yaml --workers 2 --out runs/search_toilets18
name: search_toilets18
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav
    agent: cognav
    engine: evidence
  - name: cognav-gt
    agent: cognav
    engine: evidence
    detector: {kind: gt}
  - name: fbe
    agent: fbe
  - name: fbe-gt
    agent: fbe
    detector: {kind: gt}
