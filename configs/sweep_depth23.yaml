# Session 23: a confirmed chair, sofa, bed or toilet must map a footprint at least
# min_depth_m deep along its thinnest axis (policy.min_depth_m, new). A failure analysis of
# the 16 wrong-object stops of the training houses found 8 at hallucinations on walls that
# the hanging judgement had not caught, their footprints 0.00-0.20 m deep, against
# 0.32-2.89 m for 30 true targets stopped at (chairs, sofas, beds, toilets, plants). Plants
# and tvs are left out: a small plant on a table maps 0.09 m deep, and a tv is flat. The
# rows without it are cognav-fb and cognav-gt-fb of configs/sweep_fallback23.yaml.
# Stopped after 144 of the 200 episodes, every row behind on SR and SPL: 0.25 m +4 -7
# (noisy) and +0 -3 (perfect labels), 0.15 m +4 -5; wrong-object stops 11 -> 6, timeouts
# 6 -> 12-13. Stays off (README, *A confirmed target must map deep*).
#
#   cognav eval --config configs/sweep_depth23.yaml --workers 2 --out runs/sweep_depth23
name: sweep_depth23
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-d25, agent: cognav, engine: evidence, policy: {min_depth_m: {chair: 0.25, sofa: 0.25, bed: 0.25, toilet: 0.25}}}
  - {name: cognav-gt-d25, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {min_depth_m: {chair: 0.25, sofa: 0.25, bed: 0.25, toilet: 0.25}}}
  - {name: cognav-d15, agent: cognav, engine: evidence, policy: {min_depth_m: {chair: 0.15, sofa: 0.15, bed: 0.15, toilet: 0.15}}}
