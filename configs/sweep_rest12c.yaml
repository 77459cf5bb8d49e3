# More CogNav thresholds that no sweep had chosen (session 12): done_radius (0.75 m:
# landmarks this near a goal reached or given up are no longer candidates), commit_patience
# (2: decisions without progress before a kept search goal is given up; 1 was measured in
# configs/ablation_stop.yaml) and relevant_top_k (6: categories related to the target that
# lead Contextual Search). One step down and up alone from the defaults, on the same 50
# training episodes; the defaults' row is cognav-close0.5-giveup1 of
# configs/sweep_rest12b.yaml (74.0 / 35.5). Rule: SR first, then SPL.
#
#   cognav eval --config configs/sweep_rest12c.yaml --workers 2 --out runs/sweep_rest12c
name: sweep_rest12c
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-done0.5, agent: cognav, engine: evidence, policy: {done_radius: 0.5}}
  - {name: cognav-done1.0, agent: cognav, engine: evidence, policy: {done_radius: 1.0}}
  - {name: cognav-patience3, agent: cognav, engine: evidence, policy: {search: {commit_patience: 3}}}
  - {name: cognav-topk4, agent: cognav, engine: evidence, policy: {relevant_top_k: 4}}
  - {name: cognav-topk8, agent: cognav, engine: evidence, policy: {relevant_top_k: 8}}
