# The glimpse switch (policy.search.glimpse) and react (policy.react) again, under session
# 9's defaults (confirm_score 0.85). In the headline, CogNav had the target detected at step
# 0 of Cosmos 0000 (sofa; a weak detection, too weak for its map) and mapped it at step 249,
# where fbe at 0.8, on the same frames, reached a strong detection at step 13: CogNav's
# first decision had gone elsewhere. Same 50 training episodes as
# configs/sweep_thresholds.yaml, whose cognav-m0.8-c0.85 row is the defaults.
#
#   cognav eval --config configs/ablation_glimpse2.yaml --workers 2 --out runs/ablation_glimpse2
name: ablation_glimpse2
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-glimpse, agent: cognav, engine: evidence, policy: {search: {glimpse: true}}}
  - {name: cognav-glimpse-react, agent: cognav, engine: evidence, policy: {react: true, search: {glimpse: true}}}
