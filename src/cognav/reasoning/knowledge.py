"""The embedded commonsense scorer used by default (``--scorer embedded``).

The small Gemma 3 270M base model is useful as a *scorer* (PMI-calibrated likelihoods of
"the X is usually found in the R"), not as a generator. Its scores for every cognav
category and room are computed once by ``python benchmarks/bench_commonsense.py
--write-table`` and shipped as ``reasoning/data/gemma_pmi_cache.json``: a bare install gets
the same scores without llama.cpp, bit for bit. When a query falls outside the table (an
open-vocabulary category) and the ``[local-llm]`` extra is installed, the live model answers
it; without the extra, the hand-written :class:`~cognav.reasoning.commonsense.PriorScorer`
does (logged once).

:func:`offline_scorer` is the same table without any live model: the deterministic fallback
of ``--scorer llm`` when its server fails.
"""

from __future__ import annotations

import logging
from importlib import resources

from cognav.reasoning.commonsense import CommonsenseModel, CommonsenseScorer, PriorScorer
from cognav.reasoning.policy import Relatedness

log = logging.getLogger(__name__)

TABLE = "gemma_pmi_cache.json"


def embedded_scorer() -> Relatedness:
    """Gemma PMI scores from the shipped table (live model for misses when installed)."""
    table = resources.files("cognav.reasoning").joinpath("data", TABLE)
    if not table.is_file():
        log.warning("commonsense: %s is not shipped; using the prior table", TABLE)
        return PriorScorer()
    return CommonsenseScorer.from_table(str(table), fallback=PriorScorer())


def offline_scorer() -> CommonsenseModel:
    """Gemma PMI scores from the shipped table, never a live model (misses and a missing
    table: :class:`~cognav.reasoning.commonsense.PriorScorer`). Deterministic."""
    table = resources.files("cognav.reasoning").joinpath("data", TABLE)
    if not table.is_file():
        return PriorScorer()
    return CommonsenseScorer.from_table(str(table), client=None, fallback=PriorScorer())
