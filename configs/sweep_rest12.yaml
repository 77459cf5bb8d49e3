# The thresholds of both agents that no sweep had chosen before session 12, each moved one
# step down and one step up from its default alone. CogNav: close_look_m (0.75), verify_radius
# (2.0), glimpse_score (0.5), stall_stop_m (0.9), give_up_after (2); fbe: max_goal_failures
# (3) and stall_stop_m (0.9). Same 50 training episodes as configs/ablation_retry.yaml,
# whose cognav row (74.0 / 34.7) is CogNav's defaults, and configs/sweep_fbe_fallback.yaml,
# whose fbe-c10-fb row (60.0 / 28.8) is fbe's. Rule: SR first, then SPL.
#
#   cognav eval --config configs/sweep_rest12.yaml --workers 2 --out runs/sweep_rest12
name: sweep_rest12
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-fail1, agent: fbe, max_goal_failures: 1}
  - {name: fbe-fail5, agent: fbe, max_goal_failures: 5}
  - {name: fbe-stall0.6, agent: fbe, stall_stop_m: 0.6}
  - {name: fbe-stall1.2, agent: fbe, stall_stop_m: 1.2}
  - {name: cognav-close0.5, agent: cognav, engine: evidence, policy: {search: {close_look_m: 0.5}}}
  - {name: cognav-close1.0, agent: cognav, engine: evidence, policy: {search: {close_look_m: 1.0}}}
  - {name: cognav-verify1.5, agent: cognav, engine: evidence, policy: {verify_radius: 1.5}}
  - {name: cognav-verify3.0, agent: cognav, engine: evidence, policy: {verify_radius: 3.0}}
  - {name: cognav-glimpse0.3, agent: cognav, engine: evidence, policy: {search: {glimpse_score: 0.3}}}
  - {name: cognav-glimpse0.7, agent: cognav, engine: evidence, policy: {search: {glimpse_score: 0.7}}}
  - {name: cognav-stall0.6, agent: cognav, engine: evidence, stall_stop_m: 0.6}
  - {name: cognav-stall1.2, agent: cognav, engine: evidence, stall_stop_m: 1.2}
  - {name: cognav-giveup1, agent: cognav, engine: evidence, policy: {give_up_after: 1}}
  - {name: cognav-giveup3, agent: cognav, engine: evidence, policy: {give_up_after: 3}}
