# confirm_detections (detections a candidate needs before Target Confirmation; 4 since the
# first policy) was never swept. Session 12's failure analysis found a true sofa (perfect
# labels, share 1.00, 2 views) refuted with 3 detections when no unexplored view was left.
# Same 50 training episodes as configs/ablation_retry.yaml, whose cognav row (74.0 / 34.7)
# is the default (4).
#
#   cognav eval --config configs/sweep_confirm_det.yaml --workers 2 --out runs/sweep_confirm_det
name: sweep_confirm_det
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-det2, agent: cognav, engine: evidence, policy: {confirm_detections: 2}}
  - {name: cognav-det3, agent: cognav, engine: evidence, policy: {confirm_detections: 3}}
  - {name: cognav-det6, agent: cognav, engine: evidence, policy: {confirm_detections: 6}}
