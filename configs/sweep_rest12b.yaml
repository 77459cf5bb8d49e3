# Round 2 of configs/sweep_rest12.yaml: its two CogNav winners together (close_look_m 0.5,
# give_up_after 1), and each winner with reconsider_refuted (configs/ablation_reconsider.yaml).
# Same 50 training episodes.
#
#   cognav eval --config configs/sweep_rest12b.yaml --workers 2 --out runs/sweep_rest12b
name: sweep_rest12b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-close0.5-giveup1, agent: cognav, engine: evidence, policy: {give_up_after: 1, search: {close_look_m: 0.5}}}
