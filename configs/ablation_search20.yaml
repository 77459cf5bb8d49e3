# Session 20: the search switches that are off, re-measured on the 200 training episodes
# with this session's defaults (they were last measured on 50 episodes in session 11's
# world, configs/ablation_search11.yaml, where none paid). The failure analysis of the
# noisy detector's "never detected" failures on these episodes found Contextual Search
# taking 39 % of their steps (4,718 of 12,000), against 18 % with perfect labels on the
# same episodes: context_once ends a related object's lead once its landmark is reached.
# The "off" row is cognav-md2 of configs/sweep_margin_detour19.yaml (same episodes).
#
#   cognav eval --config configs/ablation_search20.yaml --workers 2 --out runs/ablation_search20
name: ablation_search20
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-context-once, agent: cognav, engine: evidence, policy: {search: {context_once: true}}}
  - {name: cognav-beyond, agent: cognav, engine: evidence, policy: {search: {beyond: true}}}
  - {name: cognav-room-order, agent: cognav, engine: evidence, policy: {search: {room_order: true}}}
  - {name: cognav-look-tilt, agent: cognav, engine: evidence, policy: {search: {look_tilt: true}}}
