# CogNav's confirmation and refutation thresholds, never swept before (policy.confirm_share
# 0.6, policy.refute_share 0.4, policy.confirm_views 2): one changed at a time from the
# defaults. The headline's failure analysis found true beds refuted with a label share
# near 0.5 (the detector's confusions are held per view bin, so a bed read as a shelf from
# half its views sits between the two thresholds until no view is left). Same 50 training
# episodes as configs/sweep_search.yaml; the defaults' row (72.0 / 33.0 with
# stop_in_view_m 1.0) is cognav-stop1.0 of configs/sweep_stop.yaml.
#
#   cognav eval --config configs/sweep_confirm.yaml --workers 2 --out runs/sweep_confirm
name: sweep_confirm
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-share0.5, agent: cognav, engine: evidence, policy: {confirm_share: 0.5}}
  - {name: cognav-share0.7, agent: cognav, engine: evidence, policy: {confirm_share: 0.7}}
  - {name: cognav-refute0.3, agent: cognav, engine: evidence, policy: {refute_share: 0.3}}
  - {name: cognav-views3, agent: cognav, engine: evidence, policy: {confirm_views: 3}}
  - {name: cognav-views1, agent: cognav, engine: evidence, policy: {confirm_views: 1}}
