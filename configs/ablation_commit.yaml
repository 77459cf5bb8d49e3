# Commitment to a search goal (policy.search.commit): the headline's failed CogNav episodes
# switched goals 20-30 times in 500 steps (a fresh ranking every decide_every steps), where
# fbe holds its frontier until it is reached. Same 50 training episodes as
# configs/ablation_clearance.yaml (the 25 Gibson training houses, two each, seed 1).
#
#   cognav eval --config configs/ablation_commit.yaml --workers 2 --out runs/ablation_commit
name: ablation_commit
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-commit, agent: cognav, engine: evidence, policy: {search: {commit: true, commit_patience: 2}}}
  - {name: cognav-commit-p1, agent: cognav, engine: evidence, policy: {search: {commit: true, commit_patience: 1}}}
  - {name: cognav, agent: cognav, engine: evidence, policy: {search: {commit: false}}}
