# The LLM/VLM swap table: the same CogNav (llm engine) with different language models.
# The first row is the embedded Gemma 3 270M (llama.cpp, the [local-llm] extra); the others
# talk to OpenAI-compatible servers (vLLM, llama.cpp server, Ollama, a hosted API whose key
# is read from the environment variable named by api_key_env). Each row records into its
# own replay cache, so a finished table re-runs offline with
#   --set variants.<name>.llm.backend=replay
#   cognav eval --config configs/llm_swap.yaml --out runs/llm_swap
# Drop the rows you have no server for with --set, e.g. --set 'variants=[...]', or edit.
name: llm_swap
scenes: semexp:../shared/data/gibson_semexp/train_info.pbz2
episodes: sample:2
seed: 0
workers: 2
variants:
  - name: gemma3-270m
    agent: cognav
    engine: llm
    llm:
      backend: llamacpp
      cache_path: configs/cache/llm_swap_gemma3-270m.jsonl
  - name: qwen2.5-7b-instruct
    agent: cognav
    engine: llm
    llm:
      backend: openai
      model: Qwen/Qwen2.5-7B-Instruct
      base_url: http://127.0.0.1:8000/v1
      cache_path: configs/cache/llm_swap_qwen2.5-7b.jsonl
  - name: gpt-4o
    agent: cognav
    engine: llm
    llm:
      backend: openai
      model: gpt-4o
      api_key_env: OPENAI_API_KEY
      cache_path: configs/cache/llm_swap_gpt-4o.jsonl
