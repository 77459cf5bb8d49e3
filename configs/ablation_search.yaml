# The search refinements of the evidence engine (issue 11; policy.search, all off by
# default), on the same episodes: the 25 Gibson houses, one episode each.
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/ablation_search.yaml --workers 2 --out runs/ablation_search
#   cognav report runs/ablation_search                 # the failure analysis table included
#
# beyond: Broad Search by what lies beyond each frontier (room type, related objects);
# room_order: Contextual Search by the room type's likelihood of the target;
# look_tilt: the camera tilted down for plants, up for tvs;
# cheap_views: Candidate Verification from the cheapest novel view;
# close_look: a candidate with no unexplored view left is approached up close before it
#   is refuted;
# look_down_when_lost: with nowhere to go, the camera looks down while the agent turns.
# `all` has the first four switches, `all6` every one. look_tilt and cheap_views have no row
# of their own (on a 2-core machine the suite was kept short; the README says what each
# row measured): add one per switch to measure it alone.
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
  - name: close_look
    agent: cognav
    engine: evidence
    policy: {search: {close_look: true}}
  - name: look_down_when_lost
    agent: cognav
    engine: evidence
    policy: {search: {look_down_when_lost: true}}
  - name: all6
    agent: cognav
    engine: evidence
    policy:
      search:
        beyond: true
        room_order: true
        look_tilt: true
        cheap_views: true
        close_look: true
        look_down_when_lost: true
