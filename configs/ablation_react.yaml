# Deciding at once on new target evidence (policy.react): in the headline's episodes that both
# agents solved, CogNav's first Observe Target decision came 7 steps (mean) after its first
# true candidate was mapped, and every later state change (OT -> CV -> TC) waited for the
# next of every 10 steps too; fbe acts on a detection in the step it sees it. Same 50
# training episodes as configs/ablation_commit.yaml (the 25 Gibson training houses, two
# each, seed 1).
#
#   cognav eval --config configs/ablation_react.yaml --workers 2 --out runs/ablation_react
name: ablation_react
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-react, agent: cognav, engine: evidence, policy: {react: true}}
  - {name: cognav, agent: cognav, engine: evidence, policy: {react: false}}
  - {name: cognav-gt-react, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {react: true}}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {react: false}}
