# policy.reconsider_refuted (session 12): a refuted instance whose evidence has since grown
# to what confirms a candidate is no longer refuted (once per instance). The failure analysis
# of the headline found a true plant refuted on 2 detections from 1 view (Mifflinburg 0000)
# that later had 11 detections from 4 views at a share of 0.91. Same 50 training episodes
# as configs/ablation_retry.yaml, whose cognav and cognav-gt rows are the defaults.
#
#   cognav eval --config configs/ablation_reconsider.yaml --workers 2 --out runs/ablation_reconsider
name: ablation_reconsider
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-reconsider, agent: cognav, engine: evidence, policy: {reconsider_refuted: true}}
  - {name: cognav-gt-reconsider, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {reconsider_refuted: true}}
  - {name: cognav-reconsider-retry, agent: cognav, engine: evidence, policy: {reconsider_refuted: true, search: {retry_failed: true}}}
