# Session 17: which related objects may lead Contextual Search. The failure analysis of
# session 16 found CS in failed training toilet episodes led mostly by false objects (a
# "bathtub" on a sofa, a "shower" on a chair), which the map holds like real ones. A real
# object is detected again from most new views; a hallucination or a confusion belongs to
# a view (the simulated detector draws them per view bin, as real segmenters' errors are
# properties of the object and the view). policy.relevant_min_views asks a lead for that
# many distinct views (the multi-view check that confirms a target); for comparison,
# policy.relevant_min_detections asks for that many detections (from any views).
#
# 200 training episodes (8 per house, seed 1); the defaults row is "cognav" of
# configs/ablation_unrefute17.yaml (same episodes, same code but for these switches).
#
#   cognav eval --config configs/ablation_leads17.yaml --workers 2 --out runs/ablation_leads17
name: ablation_leads17
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-leadviews2
    agent: cognav
    engine: evidence
    policy: {relevant_min_views: 2}
  - name: cognav-leaddet3
    agent: cognav
    engine: evidence
    policy: {relevant_min_detections: 3}
