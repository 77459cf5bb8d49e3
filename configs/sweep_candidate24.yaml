# Session 24: policy.candidate_share swept again (0.6 since session 11, chosen on 50
# episodes where 0.4, 0.5 and 0.6 had the same successes). A probe of a training toilet
# (Coffeen 0001, with Broad Search counting turns) found the toilet mapped from step 106
# with 50 detections by step 133 and never a candidate: its votes split between toilet
# (22.1) and cabinet (21.7), a share of 0.50, where a candidate needs 0.6 and confirmation
# 0.45. The row at 0.6 is cognav-fb of configs/sweep_fallback23.yaml (the same code).
# Stopped after 143 episodes: both rows gave the same lines, two episodes lost against 0.6
# (+0 -2, two more wrong stops). 0.6 stays (README, *The candidate share, swept again*).
#
#   cognav eval --config configs/sweep_candidate24.yaml --workers 2 --out runs/sweep_candidate24
name: sweep_candidate24
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-cs50, agent: cognav, engine: evidence, policy: {candidate_share: 0.5}}
  - {name: cognav-cs45, agent: cognav, engine: evidence, policy: {candidate_share: 0.45}}
