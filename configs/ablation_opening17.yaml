# Session 17: Broad Search that prefers wide openings into unexplored space
# (policy.search.frontier_gain_m: a frontier landmark's path distance counts
# gain x ln(1 + L) metres less, L the length of the largest frontier cluster near it).
# A classic information-gain term of frontier exploration: a long frontier usually opens
# onto a room, a short one onto a corner behind furniture. The failure analysis of the
# training toilets found most failures "never detected" with the target never in view.
#
# 200 training episodes (8 per house, seed 1); the "off" rows are "cognav" of
# configs/ablation_unrefute17.yaml and cognav-gt-occ of configs/ablation_occluded16.yaml
# (same episodes and settings).
#
#   cognav eval --config configs/ablation_opening17.yaml --workers 2 --out runs/ablation_opening17
name: ablation_opening17
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-open1.5
    agent: cognav
    engine: evidence
    policy: {search: {frontier_gain_m: 1.5}}
  - name: cognav-gt-open1.5
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    policy: {search: {frontier_gain_m: 1.5}}
