# How near to stop when the target is in view (stop_in_view_m, both agents; 0.75 m was
# chosen from habitat-lab's definition of success, not swept). The headline's failures had
# CogNav circling a confirmed plant at 0.8-1.0 m from its mapped cells for 150 steps
# (Lindenwood 0003), its planner's stop region walled off by the obstacles around it. Same 50
# training episodes as configs/sweep_search.yaml and configs/sweep_fbe_c20.yaml, whose rows
# at 0.75 m (cognav 72.0 / 31.8, fbe at 0.8 and 20 cells 60.0 / 25.3) were the defaults.
# Measured (SR / SPL %): fbe 0.9 58.0 / 25.8, fbe 1.0 58.0 / 28.2 (both lose an episode:
# fbe keeps 0.75); cognav 0.9 72.0 / 32.4, cognav 1.0 72.0 / 33.0 (the same successes, 10
# shorter finishes: cognav's default is 1.0 m since).
#
#   cognav eval --config configs/sweep_stop.yaml --workers 2 --out runs/sweep_stop
name: sweep_stop
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 1
workers: 2
variants:
  - {name: fbe-stop0.9, agent: fbe, score_threshold: 0.8, stop_in_view_m: 0.9}
  - {name: fbe-stop1.0, agent: fbe, score_threshold: 0.8, stop_in_view_m: 1.0}
  - {name: cognav-stop0.9, agent: cognav, engine: evidence, stop_in_view_m: 0.9}
  - {name: cognav-stop1.0, agent: cognav, engine: evidence, stop_in_view_m: 1.0}
