# Session 16: policy.redecide_after_refute. When a refutation in a decision leaves another
# target-labelled candidate, the state is decided again with it (once), rather than falling
# to a search state until the next decision. The failure analysis found a toilet mapped as
# two instances 0.22 m apart: the first was refuted, the second (with the close detections)
# was left for Contextual Search and, four steps later, merged into the refuted first
# (Shelbyville 0002, training set, timeout).
#
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-occ and
# cognav-gt-occ of configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_redecide16.yaml --workers 2 --out runs/ablation_redecide16
name: ablation_redecide16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-redecide, agent: cognav, engine: evidence, policy: {redecide_after_refute: true}}
  - {name: cognav-gt-redecide, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {redecide_after_refute: true}}
