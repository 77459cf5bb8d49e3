# The search switches of policy.search that are off, each switched on alone from session
# 11's defaults (close_look_once, stop_in_view_m 1.0, confirm_share 0.45). They were last
# measured in older worlds (configs/ablation_search.yaml, 25 episodes before issue 10;
# configs/ablation_beyond.yaml, session 8) and none paid then. Same 50 training episodes
# as configs/sweep_confirm2.yaml, whose cognav-share0.45 row (74.0 / 34.2) is the defaults.
#
#   cognav eval --config configs/ablation_search11.yaml --workers 2 --out runs/ablation_search11
name: ablation_search11
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-beyond, agent: cognav, engine: evidence, policy: {search: {beyond: true}}}
  - {name: cognav-room-order, agent: cognav, engine: evidence, policy: {search: {room_order: true}}}
  - {name: cognav-look-tilt, agent: cognav, engine: evidence, policy: {search: {look_tilt: true}}}
  - {name: cognav-cheap-views, agent: cognav, engine: evidence, policy: {search: {cheap_views: true}}}
  - {name: cognav-context-fresh, agent: cognav, engine: evidence, policy: {search: {context_fresh: true}}}
