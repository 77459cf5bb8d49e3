# Session 16: what Contextual Search is worth with the session-16 defaults, on 200
# training episodes rather than the 25 of configs/ablation_cs.yaml (session 11). The
# failure analysis: CogNav's failed headline episodes spend a mean 114 steps in Contextual
# Search, and in its failed training toilet episodes most CS goals were led by related
# objects that do not exist (of the CS decisions traced in 10 of them, the leading
# "bathtub", "shower", "towel", "mirror" and "washing machine" instances all lay on a
# sofa, chair, plant, bed or sink: the detector's persistent false positives, labelled over
# all its classes) or by landmarks typed "bathroom" from them.
#
# 200 training episodes (8 per house, seed 1); the "on" rows are cognav-occ and
# cognav-gt-occ of configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_cs16.yaml --workers 2 --out runs/ablation_cs16
name: ablation_cs16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-no-cs, agent: cognav, engine: evidence, policy: {enabled_states: "BS,OT,CV,TC"}}
  - {name: cognav-gt-no-cs, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {enabled_states: "BS,OT,CV,TC"}}
