# cognav.frontier_goals (session 14, on): a Broad Search decision's landmark is what the
# policy chose and notes as done, but the planner heads for the anchor of the frontier
# cluster that landmark maps to (a cell on the frontier itself, as fbe's goals are), so the
# agent arrives at the edge of the unknown facing into it. The failure analysis (perfect
# labels, this set): CogNav reached skeleton nodes beside bathroom doorways and turned away
# (Klickitat 0001, Lakeville 0002), where fbe walked in and saw the toilet.
# 200 training episodes (8 per house, seed 1), like configs/ablation_unvisited.yaml, whose
# cognav, cognav-gt, fbe and fbe-gt rows are the "off" rows here.
#
#   cognav eval --config configs/ablation_frontier_goals.yaml --workers 2 --out runs/ablation_frontier_goals
name: ablation_frontier_goals
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-off, agent: cognav, engine: evidence, frontier_goals: false}
  - {name: cognav-on, agent: cognav, engine: evidence, frontier_goals: true}
  - {name: cognav-on-nearest, agent: cognav, engine: evidence, frontier_goals: true, policy: {search: {nearest_frontier: true}}}
  - {name: cognav-gt-off, agent: cognav, engine: evidence, detector: {kind: gt}, frontier_goals: false}
  - {name: cognav-gt-on, agent: cognav, engine: evidence, detector: {kind: gt}, frontier_goals: true}
