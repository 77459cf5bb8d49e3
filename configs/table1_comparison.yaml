# The comparison table (paper Table 1 style) on the 25 real Gibson houses: a random walk,
# classic frontier exploration (fbe), CogNav with the embedded evidence engine, and CogNav
# with the LLM engine (the paper's method) on the embedded Gemma 3 270M. 2 episodes per
# house (50 in all); the LLM row, slow on a CPU, runs the first 6 of them with a decision
# every 50 steps (and on arrival at each chosen landmark).
#
#   cognav eval --config configs/table1_comparison.yaml --workers 2 --out runs/table1
#
# The llm row records every answer into configs/cache/gemma3-270m.jsonl while the local model
# runs (the [local-llm] extra); once recorded, the suite re-runs offline (no model, no
# llama.cpp) with the same results:
#   cognav eval --config configs/table1_comparison.yaml --replay --workers 2 --out runs/table1-offline
# Table 2 (per-category success) is read from the same results (summary.json per_category).
name: table1_comparison
# The Gibson maps come from the data directory ($COGNAV_DATA): run
# `cognav data fetch semexp-gibson --only train` first (add `--from DIR` for a local copy).
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 0
workers: 2
variants:
  - name: random
    agent: random
  - name: fbe
    agent: fbe
  - name: cognav-evidence
    agent: cognav
    engine: evidence
  - name: cognav-llm
    agent: cognav
    engine: llm
    decide_every: 50
    max_episodes: 6
    llm:
      backend: llamacpp
      cache_path: configs/cache/gemma3-270m.jsonl
