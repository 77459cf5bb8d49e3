# Session 16: what makes two views of a candidate two views. MapInstance.distinct_viewpoints
# counts two viewpoints as one view when they lie within 0.5 m of each other and within 30°
# of bearing from the instance; so stepping 0.5 m straight towards an object gives it a
# "second view" from the same side. Real detectors' errors depend on the side an object is
# seen from (a chair from behind, a sink from above), and so do the simulated detector's
# (its confusions are held per aspect sector and range band). policy.view_separation_m
# 100 makes only a new bearing (30° or more round the object) a new view for
# confirm_views. The failure analysis: 10 of CogNav's 28 headline failures and 24 of its
# 67 training failures are wrong-object stops.
#
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-occ and
# cognav-gt-occ of configs/ablation_occluded16.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_views16.yaml --workers 2 --out runs/ablation_views16
name: ablation_views16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav-bearing, agent: cognav, engine: evidence, policy: {view_separation_m: 100.0}}
  - {name: cognav-gt-bearing, agent: cognav, engine: evidence, detector: {kind: gt}, policy: {view_separation_m: 100.0}}
