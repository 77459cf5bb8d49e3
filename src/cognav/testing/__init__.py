"""Test helpers that ship with cognav (usable by downstream tests too).

* :mod:`cognav.testing.fake_openai_server` -- a real HTTP server on 127.0.0.1 that speaks
  enough of the OpenAI API (chat completions, completions with echo/logprobs, models) to
  drive the ``openai`` backend end to end with scripted answers.
"""
