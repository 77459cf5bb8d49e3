# policy.search.retry_failed (session 12): search goals given up without being reached are
# tried again when Broad Search has no other candidate left, until given up give_up_after
# (2) times near one point. Defaults and perfect labels, each with the switch off and on;
# the same 50 training episodes as configs/sweep_candidate.yaml.
#
#   cognav eval --config configs/ablation_retry.yaml --workers 2 --out runs/ablation_retry
name: ablation_retry
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: cognav-retry, agent: cognav, engine: evidence, policy: {search: {retry_failed: true}}}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}}
  - {name: cognav-gt-retry, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {retry_failed: true}}}
