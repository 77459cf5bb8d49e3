# policy.done_radius swept again under cognav.frontier_goals (session 14): landmarks within
# this distance of a goal reached or given up are no longer candidates (0.75 m, the winner
# of configs/sweep_rest12c.yaml). The same 200 training episodes as
# configs/ablation_frontier_goals.yaml, whose cognav-on row is the 0.75 m row here.
#
#   cognav eval --config configs/sweep_done14.yaml --workers 2 --out runs/sweep_done14
name: sweep_done14
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-done0.5, agent: cognav, engine: evidence, policy: {done_radius: 0.5}}
  - {name: cognav-done1.0, agent: cognav, engine: evidence, policy: {done_radius: 1.0}}
