"""The one place that draws the core's progress (:data:`oswec_ros.progress.Progress`) as rich bars."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)


class _Bars:
    """A :data:`oswec_ros.progress.Progress`: one transient rich bar per piece of work, drawn
    until it is done or the next one starts (label, bar, done/total, elapsed, ETA; a spinner and a count when the total
    is unknown)."""

    def __init__(self, console: Console):
        self.console = console
        self.bar: Progress | None = None
        self.task = None
        self.done, self.total = 0, None

    def __call__(self, done: int, total: int | None, label: str) -> None:
        if self.bar is None or done == 0 or done < self.done or total != self.total:
            self._start(total)
        self.done = done
        self.bar.update(self.task, completed=done, description=label)
        if total is not None and done >= total:
            self.close()  # finished: the bar goes

    def _start(self, total: int | None) -> None:
        self.close()
        if total is None:
            columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                       TextColumn("{task.completed:,.0f}"), TimeElapsedColumn())
        else:
            columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                       TextColumn("ETA"), TimeRemainingColumn())
        self.bar = Progress(*columns, console=self.console, transient=True)
        self.bar.start()
        self.task, self.total = self.bar.add_task("", total=total), total

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


@contextmanager
def progress_bar(console: Console | None = None, *, enabled: bool = True) -> Iterator[_Bars | None]:
    """A progress callback for the core, drawn on ``console`` (default stderr) while the block
    runs; None (no progress) when not ``enabled``. One at a time: rich draws one live display."""
    if not enabled:
        yield None
        return
    bars = _Bars(console or Console(stderr=True))
    try:
        yield bars
    finally:
        bars.close()
