# Session 22: the planner no longer turns back and forth on the spot when the agent stands in
# the margin grown around a wall. Before, when the sub-goal lay ahead (within 15 degrees) but
# the straight 0.25 m step crossed a grown cell, and the steps 30 degrees to either side did
# too, it turned to one side, found the sub-goal more than 15 degrees off there and turned
# back, until after four alternating turns it stepped ahead anyway (the step it could have
# taken at once). On the 8 episodes of benchmarks/bench_eval.py, 105 of CogNav's 1063 steps
# were such turns. Both agents use the same planner (cognav.planning.fmm_planner), so both
# are re-run, and fbe's score threshold is swept again around its tuned 0.9. The rows before
# the change are cognav-hang0.5 / cognav-gt-hang0.5 of configs/sweep_hanging21.yaml and the
# fbe-rh* rows of configs/sweep_fbe_hanging21.yaml (same episodes).
#
#   cognav eval --config configs/sweep_dither22.yaml --workers 2 --out runs/sweep_dither22
name: sweep_dither22
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}}
  - {name: fbe-0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-0.85, agent: fbe, score_threshold: 0.85}
  - {name: fbe-0.9, agent: fbe}
  - {name: fbe-0.95, agent: fbe, score_threshold: 0.95}
  - {name: fbe-gt, agent: fbe, detector: {kind: gt}}
