# Close look once (policy.search.close_look_once): a close look whose goal the planner
# reports reached counts as done even when the agent stands farther than close_look_m from
# the candidate (the planner's stop region is the nearest reachable cells, up to 1.5 m off
# when furniture stands in the way). Without it, the policy asked for the same close look
# again at once, three times a step, and the agent turned in place until a view changed
# (Forkland 0000: steps 292-455). Same 50 training episodes as configs/sweep_search.yaml.
#
#   cognav eval --config configs/ablation_close_once.yaml --workers 2 --out runs/ablation_close_once
name: ablation_close_once
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: cognav-close-repeat, agent: cognav, engine: evidence, policy: {search: {close_look_once: false}}}
