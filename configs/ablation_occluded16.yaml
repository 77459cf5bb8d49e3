# Session 16: a target seen only above a nearer piece of furniture (its lower part hidden)
# is still a candidate. policy.height_limits gives each category the highest bottom and the
# highest top a plausible instance of it can have. The mapped bottom is where the lowest
# *seen* point lies, so a toilet whose bowl is hidden behind a 0.65 m sink cabinet maps at
# 0.65-0.80 m and, above the 0.6 m bottom limit, was no candidate. The failure analysis
# found three training toilets detected at 0.98 within the first 5-25 steps that CogNav
# never approached (Shelbyville 0000, 0002, 0006; fbe at 0.8 found each in 32-51 steps).
# What can hide an object's lower part from a camera 0.88 m up is something lower than the
# eye in front of it: low furniture, whose tops reach about 0.9 m (a kitchen counter). So
# the floor-standing categories' highest bottom becomes 0.9 m; the tops and the plant/TV
# limits are unchanged (a hallucination on an upper wall still starts above 1.4 m).
#
# 200 training episodes (8 per house, seed 1); the "off" rows are cognav-retry and
# cognav-gt-retry of configs/ablation_verify15.yaml (same episodes, the defaults).
#
#   cognav eval --config configs/ablation_occluded16.yaml --workers 2 --out runs/ablation_occluded16
name: ablation_occluded16
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - name: cognav-occ
    agent: cognav
    engine: evidence
    policy: {height_limits: {chair: [0.9, 1.6], sofa: [0.9, 1.6], bed: [0.9, 1.9], toilet: [0.9, 1.4], tv_monitor: [1.9, 2.5], plant: [1.9, 2.5]}}
  - name: cognav-gt-occ
    agent: cognav
    engine: evidence
    detector: {kind: gt}
    policy: {height_limits: {chair: [0.9, 1.6], sofa: [0.9, 1.6], bed: [0.9, 1.9], toilet: [0.9, 1.4], tv_monitor: [1.9, 2.5], plant: [1.9, 2.5]}}
