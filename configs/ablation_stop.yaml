# Stop once the target is in view and near (stop_in_view_m, both agents): the headline's
# failed CogNav episodes had timeouts with the target confirmed for 100+ steps, the agent
# within a metre of it, and the planner's stop region (0.25 m from the obstacle growth
# around the object) walled off by what stands around it. A success needs the agent within
# 1 m of the object where it can see it (habitat-lab's view points). Same 50 training
# episodes as configs/ablation_commit.yaml (the 25 Gibson training houses, two each, seed 1).
#
#   cognav eval --config configs/ablation_stop.yaml --workers 2 --out runs/ablation_stop
name: ablation_stop
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-stop0.75, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.75}
  - {name: fbe, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.0}
  - {name: cognav-stop0.75, agent: cognav, engine: evidence, stop_in_view_m: 0.75}
  - {name: fbe-stop0.5, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.5}
  - {name: cognav-stop0.5, agent: cognav, engine: evidence, stop_in_view_m: 0.5}
