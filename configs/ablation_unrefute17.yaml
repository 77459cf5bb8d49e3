# Session 17: a refutation judges the evidence an instance held when it was made. When an
# unrefuted instance merges into a refuted one, the survivor holds evidence nobody judged;
# with policy.merge_unrefutes it is no longer refuted (once per instance). The failure
# analysis found one training toilet mapped as two instances 0.22 m apart: the first
# refuted on one view, the second (with the close detections) merged into it four steps
# later and inherited the refutation (Shelbyville 0002). The other order (a refuted
# instance merged into an unrefuted one) already leaves the survivor a candidate.
#
# 200 training episodes (8 per house, seed 1). "cognav" is today's defaults, run again
# by the same code; the perfect-label "off" row is cognav-gt-occ of
# configs/ablation_occluded16.yaml (same episodes and settings).
#
#   cognav eval --config configs/ablation_unrefute17.yaml --workers 2 --out runs/ablation_unrefute17
name: ablation_unrefute17
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav
    agent: cognav
    engine: evidence
  - name: cognav-unrefute
    agent: cognav
    engine: evidence
    policy: {merge_unrefutes: true}
  - name: cognav-gt-unrefute
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    policy: {merge_unrefutes: true}
