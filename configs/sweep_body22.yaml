# Session 22, second step: the planner steps ahead out of the grown margin at once only when
# the step keeps the agent's body (planner.agent_radius) clear of every mapped obstacle and
# collision cell; otherwise it turns as before (configs/sweep_dither22.yaml stepped ahead
# whenever no straight step was open, and lost 4 more episodes than it gained on the
# training houses, most of them toilets in tight bathrooms). Re-run for both agents, with
# policy.confirm_detections 3 beside CogNav's 4 (configs/sweep_confirm22.yaml) and fbe's two
# best thresholds.
#
#   cognav eval --config configs/sweep_body22.yaml --workers 2 --out runs/sweep_body22
name: sweep_body22
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: cognav-cd3, agent: cognav, engine: evidence, policy: {confirm_detections: 3}}
  - {name: cognav-gt-cd3, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {confirm_detections: 3}}
  - {name: fbe-0.9, agent: fbe}
  - {name: fbe-0.95, agent: fbe, score_threshold: 0.95}
