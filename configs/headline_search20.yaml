# Session 20: CogNav's headline rows (configs/gibson_main.yaml's cognav and cognav-gt) with
# the two search switches that won the noisy detector's round of
# configs/ablation_search20b.yaml (context_once and room_order), run before deciding whether
# they become defaults. They did not (the README's "The search switches, re-measured").
#
#   cognav eval --config configs/headline_search20.yaml --workers 2 --out runs/headline_search20
name: headline_search20
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:4
seed: 0
workers: 2
save_traces: false
variants:
  - {name: cognav, agent: cognav, engine: evidence, policy: {search: {context_once: true, room_order: true}}}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}, max_episodes: 50, policy: {search: {context_once: true, room_order: true}}}
