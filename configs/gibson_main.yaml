# The headline comparison (issues 10 and 11): the 25 real Gibson houses, 4 sampled episodes
# per house (100, seed 0), the calibrated noisy detector, the Habitat protocol; the tuned
# frontier baseline and CogNav (evidence engine), each also with perfect labels
# (detector kind gt) beside it (CogNav's on the first 50 episodes: CPU time), and a random
# walk on the first 25 episodes as a floor.
# Every threshold is its default, and the defaults are the winners of the sweeps on the
# training houses (configs/sweep_fbe2.yaml, configs/ablation_robust.yaml,
# configs/sweep_noisy2.yaml and configs/ablation_verify.yaml, seed 1, after the detector's
# calibration step E; configs/sweep_fbe.yaml and configs/sweep_cognav.yaml before it).
# fbe runs at the three best thresholds of its sweep (configs/sweep_fbe2.yaml; 0.9 is
# SemExp's own), each spelled out so that the rows do not move with the default: CogNav is
# compared with the best of the three. Since session 21 every fbe row ignores detections
# that hang on a wall (fbe.reject_hanging, the default: configs/sweep_fbe_hanging21.yaml,
# where 0.9 won); fbe-0.9-norh is fbe at 0.9 without it, as the headline had it before.
# Since session 22 fbe-0.95 as well: after the planner's fix of that session it was one
# training episode ahead of 0.9 (67.0 % against 66.5 % SR, at 22.8 % against 26.6 % SPL;
# configs/sweep_body22.yaml), so the best of the four is the baseline.
# Since session 24 every fbe row counts the turn to a frontier (fbe.turn_m_per_rad 0.48,
# the default: configs/sweep_fbe_turn24.yaml and configs/sweep_fbe_turn24b.yaml, where it
# took fbe at 0.9 from 66.5 % to 71.5 % SR on the training houses); fbe-0.9-noturn is fbe
# at 0.9 without it, the tuned baseline of sessions 21-23.
# Since session 25 CogNav's map reads every second pixel of the depth image (its cognitive
# map's occupancy.stride 2: configs/sweep_stride25.yaml, a tie on the training houses and
# the occupancy update at 0.43 x); fbe, which lost with it there, reads every pixel.
#
#   cognav data fetch semexp-gibson --only train        # once (add --from DIR for a copy)
#   cognav eval --config configs/gibson_main.yaml --workers 2 --out runs/gibson_main
#   cognav report runs/gibson_main
# SemExp's own measurement rule on the same episodes: add --set sim.protocol=semexp.
name: gibson_main
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:4
seed: 0
workers: 2
variants:
  - {name: random, agent: random, max_episodes: 25}
  - {name: fbe-0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-0.85, agent: fbe, score_threshold: 0.85}
  - {name: fbe-0.9, agent: fbe, score_threshold: 0.9}
  - {name: fbe-0.95, agent: fbe, score_threshold: 0.95}
  - {name: fbe-0.9-norh, agent: fbe, score_threshold: 0.9, reject_hanging: false}
  - {name: fbe-0.9-noturn, agent: fbe, score_threshold: 0.9, turn_m_per_rad: 0.0}
  - {name: fbe-gt, agent: fbe, detector: {kind: gt}}
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: cognav-gt, agent: cognav, engine: evidence, detector: {kind: gt}, max_episodes: 50}
