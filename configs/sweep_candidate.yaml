# CogNav's candidate threshold (policy.candidate_share, 0.5: the target's share of an
# instance's labels that makes it a candidate), never swept before. Same 50 training
# episodes as configs/sweep_confirm2.yaml, whose cognav-share0.45 row (74.0 / 34.2) is the
# defaults before.
# Measured (SR / SPL %): 0.4 74.0 / 34.2 (identical to 0.5), 0.6 74.0 / 34.7 (the same
# successes; Wainscott 0001 378 -> 70 steps, Benevolence 0001 and Leonardo 0000 a little
# longer): the default is 0.6 since.
#
#   cognav eval --config configs/sweep_candidate.yaml --workers 2 --out runs/sweep_candidate
name: sweep_candidate
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-cand0.4, agent: cognav, engine: evidence, policy: {candidate_share: 0.4}}
  - {name: cognav-cand0.6, agent: cognav, engine: evidence, policy: {candidate_share: 0.6}}
