# policy.search.commit with perfect labels (detector kind gt): the headline's cognav-gt fell
# from 90 % to 82 % on its 50 episodes when commit became the default, every lost episode
# with the target never in view. The same 50 training episodes as configs/ablation_commit.yaml
# (the 25 Gibson training houses, two each, seed 1), commit off and on, everything else the
# defaults.
#
#   cognav eval --config configs/ablation_commit_gt.yaml --workers 2 --out runs/ablation_commit_gt
name: ablation_commit_gt
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-gt-commit, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {commit: true}}}
  - {name: cognav-gt-nocommit, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {commit: false}}}
