# Session 16: Table 3's two extreme rows on the 200 training episodes (8 per house, seed 1)
# rather than the 25 of the headline's first episodes, where BS+OT (no verification, the
# first target-labelled candidate approached and stopped at) has beaten the full process
# in sessions 8 and 10-16. The "all" rows are cognav-occ and cognav-gt-occ of
# configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_states16.yaml --workers 2 --out runs/ablation_states16
name: ablation_states16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-bs-ot, agent: cognav, engine: evidence, states: [BS, OT]}
  - {name: cognav-gt-bs-ot, agent: cognav, engine: evidence, detector: {kind: gt}, states: [BS, OT]}
