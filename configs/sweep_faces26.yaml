# Session 26: the SemExp world with its walls' faces an agent radius (0.18 m) beyond the
# navmesh's floor (cognav.scenes.semexp.trim_faces; before, 0.10 m). Every world-dependent
# choice of both agents measured again on the 200 training episodes (sample:8, seed 1):
# fbe's score threshold (0.8-0.95, with its other tuned rules) and its planner's safety
# margin (none, or the margin with CogNav's 2 m detour rule), beside CogNav's defaults.
#   cognav eval --config configs/sweep_faces26.yaml --workers 2 --out runs/sweep_faces26
name: sweep_faces26
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: cognav, agent: cognav, engine: evidence}
  - {name: fbe-0.8, agent: fbe, score_threshold: 0.8}
  - {name: fbe-0.85, agent: fbe, score_threshold: 0.85}
  - {name: fbe-0.9, agent: fbe, score_threshold: 0.9}
  - {name: fbe-0.95, agent: fbe, score_threshold: 0.95}
  - {name: fbe-0.9-m0, agent: fbe, score_threshold: 0.9, planner: {safety_margin: 0.0}}
  - {name: fbe-0.9-md2, agent: fbe, score_threshold: 0.9, planner: {margin_detour_m: 2.0}}
