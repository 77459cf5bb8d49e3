# Session 22: CogNav's verification thresholds under the planner that no longer turns back
# and forth (configs/sweep_dither22.yaml). The back-and-forth turns near a candidate gave the
# detector extra frames of it; without them a true toilet was refuted one detection short of
# policy.confirm_detections (Pinesdale 0007: 2 views, 3 detections, best score 0.99, "no
# unexplored view left"), and 7 of the 10 episodes the fix lost on the training houses were
# toilets. The thresholds were swept under the old planner; confirm_detections again here,
# and refute_looks (a refutation for want of evidence deferred while the camera barely saw
# the candidate, session 20). The defaults' rows are cognav / cognav-gt of
# configs/sweep_dither22.yaml (same episodes).
#
#   cognav eval --config configs/sweep_confirm22.yaml --workers 2 --out runs/sweep_confirm22
name: sweep_confirm22
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-cd3, agent: cognav, engine: evidence, policy: {confirm_detections: 3}}
  - {name: cognav-gt-cd3, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {confirm_detections: 3}}
  - {name: cognav-rl3, agent: cognav, engine: evidence, policy: {refute_looks: 3}}
