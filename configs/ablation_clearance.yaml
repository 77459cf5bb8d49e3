# The planner's stop region measured from the obstacle growth around an object
# (planner.goal_clearance): the headline's traces showed agents in Target Confirmation
# half a metre from the object they confirm, sent round a wall to a stop cell on its far
# side because the free band 0.25 m from the object was blocked. Both agents get it.
# Same episodes as configs/sweep_fbe2.yaml and configs/ablation_progress.yaml (the 25
# Gibson training houses, two each, seed 1). The rule is on by default since this
# comparison; the -noclear rows give the lines measured as fbe-t0.8 of sweep_fbe2 and cognav
# of ablation_progress (commits ec4b3f5 and 3332891, before the default changed).
#
#   cognav eval --config configs/ablation_clearance.yaml --workers 2 --out runs/ablation_clearance
name: ablation_clearance
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-clear, agent: cognav, engine: evidence, planner: {goal_clearance: true}}
  - {name: fbe-clear, agent: fbe, score_threshold: 0.8, planner: {goal_clearance: true}}
  - {name: cognav-noclear, agent: cognav, engine: evidence, planner: {goal_clearance: false}}
  - {name: fbe-noclear, agent: fbe, score_threshold: 0.8, planner: {goal_clearance: false}}
