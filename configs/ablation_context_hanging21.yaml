# Session 21: the hanging judgement (cognav.mapping.support) for the related objects that lead
# Contextual Search. A diagnostic run on the 47 training toilet episodes found the toilet never
# in view in 20 of them with the detector's false positives and 13 without, and those episodes
# spend 27 % of their steps in Contextual Search with them against 2 % without: made-up
# related objects draw the search away. With policy.context_hanging a related object of a
# category that stands on the floor and is not wall-mounted (RESTING_CATEGORIES and
# RESTING_CONTEXT of cognav.scenes.categories) leads Contextual Search only while its judged
# detections do not hang (the same share as policy.hanging_share).
# The rows without it are cognav-hang0.5 and cognav-gt-hang0.5 of configs/sweep_hanging21.yaml
# (the defaults now, same episodes).
#
#   cognav eval --config configs/ablation_context_hanging21.yaml --workers 2 --out runs/ablation_context_hanging21
name: ablation_context_hanging21
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-ctxhang, agent: cognav, engine: evidence, policy: {context_hanging: true}}
  - {name: cognav-gt-ctxhang, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {context_hanging: true}}
