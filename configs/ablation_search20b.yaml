# Session 20, second round after configs/ablation_search20.yaml, where context_once gained
# (+5 -1 on the noisy detector's 200 training episodes), room_order tied (+7 -6), beyond
# lost (+6 -8) and look_tilt tied on SR (+4 -4) with five wrong stops fewer: context_once
# with perfect labels, and with each of the two that tied. The "off" rows are cognav-md2
# and cognav-gt-md2 of configs/sweep_margin_detour19.yaml (same episodes).
#
#   cognav eval --config configs/ablation_search20b.yaml --workers 2 --out runs/ablation_search20b
name: ablation_search20b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-gt-context-once, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {context_once: true}}}
  - {name: cognav-context-once-room, agent: cognav, engine: evidence, policy: {search: {context_once: true, room_order: true}}}
  - {name: cognav-context-once-tilt, agent: cognav, engine: evidence, policy: {search: {context_once: true, look_tilt: true}}}
