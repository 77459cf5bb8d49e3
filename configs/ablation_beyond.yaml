# Broad Search by what lies beyond a frontier (policy.search.beyond: the room type of the
# region a frontier landmark adjoins and the objects mapped near it, against the path
# length) and Contextual Search ordered by room-type likelihood (room_order), re-measured
# on top of commit and stop_in_view_m (configs/ablation_commit.yaml, ablation_stop.yaml).
# Same 50 training episodes (the 25 Gibson training houses, two each, seed 1).
#
#   cognav eval --config configs/ablation_beyond.yaml --workers 2 --out runs/ablation_beyond
name: ablation_beyond
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-commit-stop-beyond, agent: cognav, engine: evidence, stop_in_view_m: 0.75, policy: {search: {commit: true, beyond: true}}}
  - {name: cognav-commit-stop-beyond-room, agent: cognav, engine: evidence, stop_in_view_m: 0.75, policy: {search: {commit: true, beyond: true, room_order: true}}}
