# policy.search.frontiers_after_context (session 13): a Contextual Search goal the agent
# reached keeps landmarks near it out of CS, OT and CV, but not out of Broad Search. The
# headline's Beechwood 0002 (toilet) reached a CS goal 0.5 m from a bathroom's doorway, and
# the doorway's frontier was never chosen again. Same 50 training episodes; the defaults'
# rows are cognav-faceconf and cognav-gt-faceconf of configs/ablation_face_confirmed.yaml.
#
#   cognav eval --config configs/ablation_frontiers_after_context.yaml --workers 2 --out runs/ablation_frontiers_after_context
name: ablation_frontiers_after_context
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-fac, agent: cognav, engine: evidence, policy: {search: {frontiers_after_context: true}}}
  - {name: cognav-gt-fac, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {frontiers_after_context: true}}}
