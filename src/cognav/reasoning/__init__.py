"""Cognitive reasoning: LLM and VLM clients, prompts, the cognitive states and the policy.

Sub-packages and modules:

* :mod:`cognav.reasoning.llm` -- the one LLM client protocol (:class:`~cognav.reasoning.llm.
  base.LLMClient`: chat, schema-validated JSON, log-prob scoring, a call log) and its
  backends: any OpenAI-compatible HTTP server, a local GGUF through llama.cpp, and the
  record/replay cache that makes an evaluation re-run offline bit for bit;
* :mod:`cognav.reasoning.vlm` and :mod:`cognav.reasoning.som` -- Set-of-Mark queries to a
  vision-language model (room type, relation of two marked instances, same instance) and
  the rendering of masks and numbered marks on an RGB frame; the scene-graph refiner hook;
* the prompt builder, the commonsense scorer and the five-state cognitive policy.
"""
