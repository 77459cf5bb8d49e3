# Session 17: CogNav's evidence thresholds, swept again on 200 training episodes. They
# were chosen on 25-50 training episodes in sessions 5-12, some in older worlds and under
# older detector settings: map.instances.min_score (0.8: detections below it are not
# mapped), policy.confirm_score (0.85: the best score that confirms a target),
# policy.confirm_detections (4), policy.refute_share (0.4) and policy.search.close_look_m
# (0.5 m: how near a close look goes; the camera reads no depth nearer than 0.5 m, and at
# 0.5 m it sees nothing lower than 0.57 m, so a close look that near may map nothing new).
# Each moved one step down and one up alone (refute_share down only: up it would refute
# at a share that still makes a candidate; close_look_m up only: it was 0.75 before
# session 12).
#
# 200 training episodes (8 per house, seed 1); "cognav" is today's defaults in the same
# run (session 17's partial run of these moves was lost with its machine; session 18 ran
# them all again).
#
#   cognav eval --config configs/sweep_verify17.yaml --workers 2 --out runs/sweep_verify17
name: sweep_verify17
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav
    agent: cognav
    engine: evidence
  - name: cognav-minscore0.85
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.85}}
  - name: cognav-confscore0.9
    agent: cognav
    engine: evidence
    policy: {confirm_score: 0.9}
  - name: cognav-closelook1.0
    agent: cognav
    engine: evidence
    policy: {search: {close_look_m: 1.0}}
  - name: cognav-minscore0.75
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.75}}
  - name: cognav-confscore0.8
    agent: cognav
    engine: evidence
    policy: {confirm_score: 0.8}
  - name: cognav-confdet3
    agent: cognav
    engine: evidence
    policy: {confirm_detections: 3}
  - name: cognav-confdet5
    agent: cognav
    engine: evidence
    policy: {confirm_detections: 5}
  - name: cognav-refute0.3
    agent: cognav
    engine: evidence
    policy: {refute_share: 0.3}
  - name: cognav-closelook0.75
    agent: cognav
    engine: evidence
    policy: {search: {close_look_m: 0.75}}
