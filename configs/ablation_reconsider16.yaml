# Session 16: policy.reconsider_refuted (off since session 12, measured then on 50
# training episodes) re-measured on 200 with the session-16 defaults. A refuted instance
# that the confirmation rule would confirm now is no longer refuted, once per instance.
# The failure analysis found a toilet mapped as two instances 0.22 m apart; the first was
# refuted on one view and one detection, and four steps later the second, with the close
# detections (0.94), merged into it, so the toilet stayed refuted (Shelbyville 0002,
# training set, timeout).
#
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-occ and
# cognav-gt-occ of configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_reconsider16.yaml --workers 2 --out runs/ablation_reconsider16
# These rows ran at commit f028870, where reconsider_refuted also reinstated an instance
# dropped for failed approaches at once; from the next commit it does not
# (configs/ablation_reconsider16b.yaml), so at HEAD these rows run the refined rule.
name: ablation_reconsider16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-reconsider, agent: cognav, engine: evidence, policy: {reconsider_refuted: true}}
  - {name: cognav-gt-reconsider, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {reconsider_refuted: true}}
