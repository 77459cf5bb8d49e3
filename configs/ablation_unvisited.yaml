# policy.search.unvisited_frontiers (session 14, off): a reached goal keeps the frontier
# landmarks near it (within done_radius) out of Broad Search only once the agent has been
# within ε of them; the goal's own landmark (within unvisited_own_m, 0.3 m) stays done.
# The failure analysis: with perfect labels fbe saw the toilet in 18 of the headline's 21
# toilet episodes, CogNav far fewer; in Lakeville 0002 (this set, perfect labels) a
# corridor to the bathrooms began 0.6 m from a reached Broad Search goal and was never a
# candidate again. unvisited_own_m 0 drops the own-goal rule (a goal reached from afar may
# then be chosen again). 200 training episodes (8 per house, seed 1) rather than 50:
# 50 episodes move by 2-3 episodes on changes that do nothing systematic. Measured before
# cognav.frontier_goals was on: every CogNav row sets it off, as it was then.
#
#   cognav eval --config configs/ablation_unvisited.yaml --workers 2 --out runs/ablation_unvisited
name: ablation_unvisited
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav, agent: cognav, engine: evidence, frontier_goals: false}
  - {name: cognav-unvisited, agent: cognav, engine: evidence, frontier_goals: false, policy: {search: {unvisited_frontiers: true}}}
  - {name: cognav-unvisited-own0, agent: cognav, engine: evidence, frontier_goals: false, policy: {search: {unvisited_frontiers: true, unvisited_own_m: 0.0}}}
  - {name: cognav-gt, agent: cognav, engine: evidence, frontier_goals: false, detector: {kind: gt}}
  - {name: cognav-gt-unvisited, agent: cognav, engine: evidence, frontier_goals: false, detector: {kind: gt}, policy: {search: {unvisited_frontiers: true}}}
  - {name: cognav-gt-unvisited-own0, agent: cognav, engine: evidence, frontier_goals: false, detector: {kind: gt}, policy: {search: {unvisited_frontiers: true, unvisited_own_m: 0.0}}}
  - {name: cognav-nearest, agent: cognav, engine: evidence, frontier_goals: false, policy: {search: {nearest_frontier: true}}}
  - {name: cognav-gt-nearest, agent: cognav, engine: evidence, frontier_goals: false, detector: {kind: gt}, policy: {search: {nearest_frontier: true}}}
  - {name: fbe, agent: fbe}
  - {name: fbe-gt, agent: fbe, detector: {kind: gt}}
