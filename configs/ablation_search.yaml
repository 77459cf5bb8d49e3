# The search refinements of the evidence engine (issue 11; policy.search, all off by
# default), each on its own against the engine as it is, and all together, on the same
# episodes: the 25 Gibson houses, one episode each.
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/ablation_search.yaml --workers 2 --out runs/ablation_search
#   cognav report runs/ablation_search                 # the failure analysis table included
#
# beyond: Broad Search by what lies beyond each frontier (room type, related objects);
# room_order: Contextual Search by the room type's likelihood of the target;
# look_tilt (camera tilted down for plants, up for tvs) and cheap_views (Candidate
# Verification from the cheapest novel view) run inside `all` only: on a 2-core machine the
# suite is kept to four rows (add a row per switch to measure each alone).
name: ablation_search
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:1
seed: 0
workers: 2
variants:
  - name: cognav
    agent: cognav
    engine: evidence
  - name: beyond
    agent: cognav
    engine: evidence
    policy: {search: {beyond: true}}
  - name: room_order
    agent: cognav
    engine: evidence
    policy: {search: {room_order: true}}
  - name: all
    agent: cognav
    engine: evidence
    policy: {search: {beyond: true, room_order: true, look_tilt: true, cheap_views: true}}
