"""The progress bar of a suite run: finished/total, ETA, running SR and SPL per variant."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

if TYPE_CHECKING:
    pass


from cognav.eval.results import result_key

log = logging.getLogger(__name__)


class SuiteProgress:
    """Progress on stderr: a rich progress bar per variant (ETA, running SR/SPL) when the
    console is a terminal, and one line per finished episode; nothing with ``quiet``."""

    def __init__(
        self,
        variants: Sequence[str],
        totals: Mapping[str, int],
        done: Sequence[Mapping[str, Any]],
        console: Console | None = None,
        quiet: bool = False,
    ) -> None:
        self.console = console or Console(stderr=True)
        self.quiet = quiet
        self.variants = list(variants)
        self.totals = dict(totals)
        self._stats: dict[str, list[tuple[bool, float]]] = {v: [] for v in variants}
        for line in done:
            name = result_key(line)[0]
            if name in self._stats:
                self._stats[name].append((bool(line["success"]), float(line["spl"])))
        self.bar: Progress | None = None
        self._tasks: dict[str, TaskID] = {}
        if not quiet and self.console.is_terminal:
            self.bar = Progress(
                TextColumn("{task.description:<20}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[stats]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=self.console,
                transient=False,
            )

    def _text(self, name: str) -> str:
        st = self._stats[name]
        if not st:
            return "SR  -    SPL  -   "
        sr = sum(s for s, _ in st) / len(st)
        spl = sum(p for _, p in st) / len(st)
        return f"SR {sr:.2f} SPL {spl:.2f}"

    def __enter__(self) -> SuiteProgress:
        if self.bar is not None:
            for name in self.variants:
                self._tasks[name] = self.bar.add_task(
                    name,
                    total=self.totals.get(name, 0),
                    completed=len(self._stats[name]),
                    stats=self._text(name),
                )
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()

    def finished(self, line: Mapping[str, Any]) -> None:
        name = result_key(line)[0]
        if name not in self._stats:
            return
        self._stats[name].append((bool(line["success"]), float(line["spl"])))
        if self.bar is not None:
            self.bar.update(self._tasks[name], advance=1, stats=self._text(name))
        if not self.quiet:
            mark = "[green]✓[/]" if line["success"] else "[red]✗[/]"
            why = f" [dim]{line.get('failure')}[/]" if line.get("failure") else ""
            what = f"{name} {line['scene']} {line['episode_id']} {line['object_category']}"
            self.console.print(
                f"{mark} {escape(what)}: spl={float(line['spl']):.2f} steps={line['steps']} "
                f"({float(line['wall_time_s']):.1f}s){why}",
                highlight=False,
                soft_wrap=True,
            )

    def failed(self, variant: str, scene: str, episode_id: str, error: str) -> None:
        if not self.quiet:
            first = error.strip().splitlines()[-1] if error.strip() else "error"
            self.console.print(
                f"[red]![/] {escape(f'{variant} {scene} {episode_id}: {first}')}",
                highlight=False,
                soft_wrap=True,
            )
