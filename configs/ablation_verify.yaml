# Issue 11's verification and navigation changes, each switched off alone, on the same
# episodes: the 25 Gibson training houses, one episode each, seed 1 (the sweeps' episodes,
# not the comparison's). fbe gets the planner change too (same planner), so it has a row
# without it.
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/ablation_verify.yaml --workers 2 --out runs/ablation_verify
#   cognav report runs/ablation_verify
#
# stall: the planner reports that it cannot bring the agent closer (planner.stall_window
#   calls within planner.stall_distance); the agent then stops if it stands within
#   stall_stop_m of the object it approaches, else gives the goal up;
# height: a target-labelled instance whose mapped points start or end higher than its
#   category can (policy.height_limits) is no candidate.
# The last two CogNav rows sweep the confirmation thresholds not swept before (a winner
# becomes the default): confirm_score (one target detection scored at least this, with
# close_look so that an unconfirmed candidate is seen up close before it is refuted) and a
# stricter confirm_share.
name: ablation_verify
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
# It ran before the sweep of configs/sweep_noisy2.yaml changed the defaults (commit
# c7b90f1): the rows below pin the settings of then (CogNav min_score 0.7, confirm_score
# 0, close_look off; fbe at 0.9), so that the file still measures what the README reports.
variants:
  - name: cognav
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.7}}
    policy: {confirm_score: 0.0, search: {close_look: false}}
  - name: cognav-no-height
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.7}}
    policy: {height_limits: {}, confirm_score: 0.0, search: {close_look: false}}
  - name: cognav-no-stall
    agent: cognav
    engine: evidence
    planner: {stall_window: 0}
    map: {instances: {min_score: 0.7}}
    policy: {confirm_score: 0.0, search: {close_look: false}}
  - name: cognav-confirm-score-0.9
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.7}}
    policy: {confirm_score: 0.9, search: {close_look: true}}
  - name: cognav-confirm-share-0.75
    agent: cognav
    engine: evidence
    map: {instances: {min_score: 0.7}}
    policy: {confirm_share: 0.75, confirm_score: 0.0, search: {close_look: false}}
  - {name: fbe, agent: fbe, score_threshold: 0.9}
  - {name: fbe-no-stall, agent: fbe, score_threshold: 0.9, planner: {stall_window: 0}}
