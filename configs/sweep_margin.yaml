# Session 13: the planner's safety_margin (m of obstacle growth beyond the 0.18 m agent
# radius; 0.05 before) had never been swept. Both agents share the planner, so both are
# swept, each a step down (0, the radius alone) and a step up (0.1), on the 50 training
# episodes (sample:2, seed 1). The CogNav defaults' row is cognav-close0.5-giveup1 of
# configs/sweep_rest12b.yaml; fbe's is fbe-0.8 here. Rule: SR, then SPL.
# Result: fbe 0 (62.0 / 28.5 against 60.0 / 28.8) is fbe's default now
# (fbe.FBE_SAFETY_MARGIN); CogNav keeps 0.05 (0: 70.0, 0.1: 66.0, against 74.0).
#
#   cognav eval --config configs/sweep_margin.yaml --workers 2 --out runs/sweep_margin
#
# The row fbe-0.8 names the margin it ran with (0.05, fbe's default when it ran), so that the
# file repeats the sweep under the new default too.
name: sweep_margin
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-0.8, agent: fbe, score_threshold: 0.8, planner: {safety_margin: 0.05}}
  - {name: cognav-margin0, agent: cognav, engine: evidence, planner: {safety_margin: 0.0}}
  - {name: fbe-0.8-margin0, agent: fbe, score_threshold: 0.8, planner: {safety_margin: 0.0}}
  - {name: cognav-margin0.1, agent: cognav, engine: evidence, planner: {safety_margin: 0.1}}
  - {name: fbe-0.8-margin0.1, agent: fbe, score_threshold: 0.8, planner: {safety_margin: 0.1}}
