# Session 15: two rules against turning in place for the rest of an episode, for both agents.
# - planner.forget_all (on): when no path exists even after the marks within forget_radius
#   are dropped, every collision mark is dropped and planning retried (Benevolence 0001:
#   marks 3 m away closed the only doorway out; CogNav turned in place for 350 steps).
# - cognav.lift_bans / fbe.lift_bans (on): when every frontier lies near a banned goal, the
#   bans of goals given up (stalled or unreachable; not of goals reached) are lifted rather
#   than turning in place (Woodbine 0000: all frontiers reachable, all banned, 400 steps in
#   place). Run at commit dbf3960, which lifted every ban; the "on" rows again at 497013c
#   (only the given-up bans): the same results, episode for episode.
# The failure analysis of the headline (runs/gibson_main14) found both, in 3 of CogNav's 4
# "stuck" episodes. 200 training episodes (8 per house, seed 1), as the other session-14/15
# ablations; the "-off" rows turn both rules off.
#
#   cognav eval --config configs/ablation_unstick.yaml --workers 2 --out runs/ablation_unstick
name: ablation_unstick
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
# The cognav rows set policy.retry_given_up_m to 0, as they ran (before it became 2 m).
variants:
  - {name: fbe-off, agent: fbe, lift_bans: false, planner: {forget_all: false}}
  - {name: fbe-on, agent: fbe}
  - {name: cognav-off, agent: cognav, engine: evidence, lift_bans: false, planner: {forget_all: false}, policy: {retry_given_up_m: 0.0}}
  - {name: cognav-on, agent: cognav, engine: evidence, policy: {retry_given_up_m: 0.0}}
  - {name: fbe-gt-off, agent: fbe, detector: {kind: gt}, lift_bans: false, planner: {forget_all: false}}
  - {name: fbe-gt-on, agent: fbe, detector: {kind: gt}}
  - {name: cognav-gt-off, agent: cognav, engine: evidence, detector: {kind: gt}, lift_bans: false, planner: {forget_all: false}, policy: {retry_given_up_m: 0.0}}
  - {name: cognav-gt-on, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {retry_given_up_m: 0.0}}
