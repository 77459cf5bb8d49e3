"""cognav: zero-shot object-goal navigation with an LLM-driven cognitive process (CogNav).

The package is split by role (see ``DESIGN.md``): :mod:`cognav.core` holds the shared value
types and frame conventions, :mod:`cognav.scenes` the scene representation and importers,
:mod:`cognav.sim` the embedded ObjectNav simulator, :mod:`cognav.agents` the agents and
:mod:`cognav.eval` the episode runner.
"""

__version__ = "0.1.0"
