# Session 16, second round: policy.reconsider_refuted as refined in commit 82e3d1f:
# it no longer reinstates an instance dropped for failed approaches (give_up_after; that
# is retry_given_up_m's business, near it). configs/ablation_reconsider16.yaml ran the
# first version, which re-approached such an instance at once.
#
# policy.reconsider_refuted (off since session 12, measured then on 50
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
#   cognav eval --config configs/ablation_reconsider16b.yaml --workers 2 --out runs/ablation_reconsider16b
name: ablation_reconsider16b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-reconsider-b, agent: cognav, engine: evidence, policy: {reconsider_refuted: true}}
  - {name: cognav-gt-reconsider-b, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {reconsider_refuted: true}}
