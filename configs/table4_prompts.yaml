# The prompt ablation (paper Table 4), LLM engine: which parts of the landmark-centred
# prompt the LLM sees. Rows in the paper's order: only object categories, remove edges,
# remove room type, remove spatial information, remove navigation history, complete.
#   cognav eval --config configs/table4_prompts.yaml --workers 2 --out runs/table4
# All rows share one replay cache (answers are keyed by prompt, so rows never mix). The
# embedded model is slow on a CPU: each row runs the first of Table 1's episodes, with a
# decision every 50 steps (and on arrival). Offline re-run from the recorded answers:
#   cognav eval --config configs/table4_prompts.yaml --replay --out runs/table4-offline
name: table4_prompts
# The Gibson maps come from the data directory ($COGNAV_DATA): run
# `cognav data fetch semexp-gibson --only train` first (add `--from DIR` for a local copy).
scenes: semexp:data:semexp-gibson/train/train_info.pbz2
episodes: sample:2
seed: 0
max_episodes: 1
workers: 2
variants:
  - name: only_categories
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: only_categories
    llm: &gemma
      backend: llamacpp
      cache_path: configs/cache/gemma3-270m.jsonl
  - name: no_edges
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: no_edges
    llm: *gemma
  - name: no_room_type
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: no_room_type
    llm: *gemma
  - name: no_spatial
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: no_spatial
    llm: *gemma
  - name: no_history
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: no_history
    llm: *gemma
  - name: full
    agent: cognav
    engine: llm
    decide_every: 50
    prompt_ablation: full
    llm: *gemma
