# Session 23: Broad Search leaves pockets for last (policy.search.pocket_m2, new): a
# frontier landmark whose unknown space beyond is a component enclosed by mapped cells
# smaller than pocket_m2 square metres (a shadow behind a table or a bed) ranks with the
# explored ones. A failure analysis of the training houses with perfect labels found the
# agent walking 8 m back to a 2.7 m2 shadow beside a dining table while the bathroom it had
# passed stayed unseen (Pomaria 0000, toilet). The rows without it are cognav-fb and
# cognav-gt-fb of configs/sweep_fallback23.yaml (the same code with pocket_m2 0).
# Stopped after 115 of the 200 episodes, every row behind on SR and SPL: 3 m2 +1 -3
# (noisy) and +3 -5 (perfect labels), 8 m2 +2 -4 and +3 -7. Stays off (README, *Broad
# Search leaves pockets for last*).
#
#   cognav eval --config configs/sweep_pocket23.yaml --workers 2 --out runs/sweep_pocket23
name: sweep_pocket23
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-pk3, agent: cognav, engine: evidence, policy: {search: {pocket_m2: 3.0}}}
  - {name: cognav-gt-pk3, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {pocket_m2: 3.0}}}
  - {name: cognav-pk8, agent: cognav, engine: evidence, policy: {search: {pocket_m2: 8.0}}}
  - {name: cognav-gt-pk8, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {search: {pocket_m2: 8.0}}}
