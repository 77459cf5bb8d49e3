# cognav.face_confirmed (session 13): in the stop state (Target Confirmation), an agent
# within stop_in_view_m of the confirmed instance that does not detect it in the current
# frame turns towards it first, once per spot. The headline's Hanson 0002 (plant) had its
# plant confirmed 0.9 m away, was led on a detour round the furniture to the planner's stop
# region, gave the instance up and timed out. Same 50 training episodes; the defaults' rows
# are cognav-close0.5-giveup1 of configs/sweep_rest12b.yaml and cognav-gt of
# configs/ablation_nearest.yaml.
#
#   cognav eval --config configs/ablation_face_confirmed.yaml --workers 2 --out runs/ablation_face_confirmed
name: ablation_face_confirmed
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: cognav-faceconf, agent: cognav, engine: evidence, face_confirmed: true}
  - {name: cognav-gt-faceconf, agent: cognav, engine: evidence, face_confirmed: true, detector: {kind: gt}}
