# The prompt ablation (paper Table 4), LLM engine: which parts of the landmark-centred
# prompt the LLM sees. Rows in the paper's order: only object categories, remove edges,
# remove room type, remove spatial information, remove navigation history, complete.
#   cognav eval --config configs/table4_prompts.yaml --workers 2 --out runs/table4
# All rows share one replay cache (answers are keyed by prompt, so rows never mix).
name: table4_prompts
scenes: semexp:../shared/data/gibson_semexp/train_info.pbz2
episodes: sample:2
seed: 0
workers: 2
variants:
  - name: only_categories
    agent: cognav
    engine: llm
    prompt_ablation: only_categories
    llm: &gemma
      backend: llamacpp
      cache_path: configs/cache/table4_llm.jsonl
  - name: no_edges
    agent: cognav
    engine: llm
    prompt_ablation: no_edges
    llm: *gemma
  - name: no_room_type
    agent: cognav
    engine: llm
    prompt_ablation: no_room_type
    llm: *gemma
  - name: no_spatial
    agent: cognav
    engine: llm
    prompt_ablation: no_spatial
    llm: *gemma
  - name: no_history
    agent: cognav
    engine: llm
    prompt_ablation: no_history
    llm: *gemma
  - name: full
    agent: cognav
    engine: llm
    prompt_ablation: full
    llm: *gemma
