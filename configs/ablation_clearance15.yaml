# map.landmark_clearance_m (session 15): the landmark graph is built on the explored cells
# farther than this from every obstacle (default: the agent radius, 0.18 m). A corridor
# narrower than about 0.5 m breaks the graph, and the frontiers beyond it are no Broad
# Search candidates (no path), although the planner squeezes through at half the radius.
# The failure analysis found toilets behind such corridors never in view (Tolstoy 0002,
# Lakeville 0000: with 0.09 m, the planner's squeeze, Lakeville 0000 is found at step 237).
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-on and
# cognav-gt-on of configs/ablation_unstick.yaml (same episodes, same defaults).
#
#   cognav eval --config configs/ablation_clearance15.yaml --workers 2 --out runs/ablation_clearance15
name: ablation_clearance15
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
# The cognav rows set policy.retry_given_up_m to 0, as they ran (before it became 2 m).
variants:
  - {name: cognav-clear0.09, agent: cognav, engine: evidence, map: {landmark_clearance_m: 0.09}, policy: {retry_given_up_m: 0.0}}
  - {name: cognav-gt-clear0.09, agent: cognav, engine: evidence, detector: {kind: gt}, map: {landmark_clearance_m: 0.09}, policy: {retry_given_up_m: 0.0}}
