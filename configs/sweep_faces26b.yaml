# Session 26, after configs/sweep_faces26.yaml: in the world with walls an agent radius
# beyond the floor, fbe's best threshold on the 200 training episodes was 0.95 and the planner
# margin with CogNav's 2 m detour rule beat the margin alone at 0.9 (+6); the two together,
# and the rule at 0.85, the next-best threshold.
#   cognav eval --config configs/sweep_faces26b.yaml --workers 2 --out runs/sweep_faces26b
name: sweep_faces26b
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:8
seed: 1
workers: 2
save_traces: false
variants:
  - {name: fbe-0.95-md2, agent: fbe, score_threshold: 0.95, planner: {margin_detour_m: 2.0}}
  - {name: fbe-0.85-md2, agent: fbe, score_threshold: 0.85, planner: {margin_detour_m: 2.0}}
