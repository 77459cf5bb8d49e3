# Session 24: Broad and Contextual Search count the turn a landmark asks for
# (policy.search.turn_m_per_rad with turn_in_context, new): a landmark's path costs that
# many metres more per radian the agent turns from its heading to set off along it. A turn on the spot costs a
# step as a step forward does: with the task's 30 deg turns and 0.25 m steps one step's
# worth is 0.48 m per radian. The failure analysis of session 23's training run with traces
# found 47 % of CogNav's steps turns on the spot, 21 % within six steps of a new goal. The
# rows without it are cognav-fb and cognav-gt-fb of configs/sweep_fallback23.yaml (the same
# code with turn_m_per_rad 0).
# Stopped after 140 of the 200 episodes, both rows behind: +5 -7 (noisy), +4 -8 (perfect
# labels). Off (README, *Counting the turn to a goal*).
#
#   cognav eval --config configs/sweep_turn24.yaml --workers 2 --out runs/sweep_turn24
name: sweep_turn24
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-tn48, agent: cognav, engine: evidence, policy: {search: {turn_m_per_rad: 0.48, turn_in_context: true}}}
  - {name: cognav-gt-tn48, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {turn_m_per_rad: 0.48, turn_in_context: true}}}
