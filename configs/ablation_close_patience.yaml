# policy.search.close_look_patience (session 12): a close look that gets no
# commit_progress_m (0.5 m) nearer its candidate in this many decisions in a row is over.
# The headline's Forkland 0000 spent 341 steps in Candidate Verification on close looks at
# one plant that never ended. Same 50 training episodes; the defaults' rows are
# cognav-close0.5-giveup1 of configs/sweep_rest12b.yaml and cognav-gt of
# configs/ablation_nearest.yaml.
#
#   cognav eval --config configs/ablation_close_patience.yaml --workers 2 --out runs/ablation_close_patience
name: ablation_close_patience
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-patience2, agent: cognav, engine: evidence, policy: {search: {close_look_patience: 2}}}
  - {name: cognav-gt-patience2, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {close_look_patience: 2}}}
