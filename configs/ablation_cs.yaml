# Contextual Search under the noisy detector: CogNav's failed episodes spend most of their
# steps in CS (README, Failure analysis), led by related objects that are often the
# detector's clutter. Two variants against the defaults (the `cognav` row of
# configs/ablation_issue11.yaml, the same episodes): CS led only by related objects seen
# at least three times, and no CS at all. 25 Gibson training houses, one episode each,
# seed 1.
#
#   cognav eval --config configs/ablation_cs.yaml --workers 2 --out runs/ablation_cs
name: ablation_cs
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 1
workers: 2
variants:
  - {name: cs-min3, agent: cognav, engine: evidence, policy: {relevant_min_detections: 3}}
  - {name: no-cs, agent: cognav, engine: evidence, policy: {enabled_states: "BS,OT,CV,TC"}}
