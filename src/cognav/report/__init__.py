"""Pictures and reports: top-down maps, first-person frames."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from cognav.report.html import build_report
    from cognav.report.plots import (
        plot_failures,
        plot_sr_spl,
        plot_state_dynamics,
        state_entropy,
        state_ratio,
    )
    from cognav.report.tables import (
        Results,
        Table,
        all_tables,
        category_table,
        comparison_table,
        failure_table,
        llm_table,
        load_results,
        prompt_ablation_table,
        state_ablation_table,
        tables_html,
        tables_markdown,
        timing_table,
        variant_metrics,
    )
    from cognav.report.video import episode_video

# Exports load their module on first use, so that ``import cognav.report.maps`` stays light.
_EXPORTS: dict[str, str] = {
    "build_report": "cognav.report.html",
    "episode_video": "cognav.report.video",
    **{
        n: "cognav.report.plots"
        for n in (
            "plot_failures",
            "plot_sr_spl",
            "plot_state_dynamics",
            "state_entropy",
            "state_ratio",
        )
    },
    **{
        n: "cognav.report.tables"
        for n in (
            "Results",
            "Table",
            "all_tables",
            "category_table",
            "comparison_table",
            "failure_table",
            "llm_table",
            "load_results",
            "prompt_ablation_table",
            "state_ablation_table",
            "tables_html",
            "tables_markdown",
            "timing_table",
            "variant_metrics",
        )
    },
}

__all__ = [
    "Results",
    "Table",
    "all_tables",
    "build_report",
    "category_table",
    "comparison_table",
    "episode_video",
    "failure_table",
    "llm_table",
    "load_results",
    "plot_failures",
    "plot_sr_spl",
    "plot_state_dynamics",
    "prompt_ablation_table",
    "state_ablation_table",
    "state_entropy",
    "state_ratio",
    "tables_html",
    "tables_markdown",
    "timing_table",
    "variant_metrics",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'cognav.report' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
