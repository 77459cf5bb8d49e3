# Session 25: which objects lead Contextual Search. A probe of every CS decision on these
# 200 episodes (CogNav's defaults, the noisy detector) matched the object each CS goal's
# landmark faced against the world: 425 were real objects of that category, 329 were not
# there (a hallucination or a confusion of a category the world holds), and 553 were of a
# category the world never holds. The SemExp Gibson maps annotate 15 categories; a bathtub,
# a shower, a towel, a mirror, a table or a nightstand is unlabelled structure there or
# absent, so every detection of one is the detector's invention (in a real house most
# would be real). Leads and false leads show the same evidence (detections, views, vote
# share, score: no threshold separates them). Two variants against the defaults (the row
# cognav-fb of configs/sweep_fallback23.yaml, the same code): related objects only of the
# categories the dataset annotates (policy.context_categories), and no Contextual Search.
# Result (SR / SPL %, against the defaults' 76.5 / 34.1): the dataset's categories 72.0 /
# 33.3 (+3 -12, toilets 26 -> 20 of 47, timeouts 7 -> 16: the top six related categories
# then include barely related ones, e.g. a bed or a vase for a toilet); no Contextual
# Search 76.0 / 33.7 (+13 -14: never detected 22 -> 14, timeouts 7 -> 13). Neither is
# taken (README, *Which objects lead Contextual Search*).
#
#   cognav eval --config configs/sweep_context25.yaml --workers 2 --out runs/sweep_context25
name: sweep_context25
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-semexp
    agent: cognav
    engine: evidence
    policy:
      context_categories: [chair, sofa, plant, bed, toilet, tv_monitor, dining_table, oven, sink, refrigerator, book, clock, vase, cup, bottle]
  - {name: cognav-nocs, agent: cognav, engine: evidence, policy: {enabled_states: "BS,OT,CV,TC"}}
