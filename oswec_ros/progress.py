"""How the core reports the progress of long work: a callback; only ``oswec_ros.commands`` draws it.

A :data:`Progress` is called ``progress(done, total, label)``: ``done`` units of ``total``
(None: not known in advance, e.g. the records of a file read in chunks) of the work that
``label`` names. A call with ``done == 0`` starts a new piece of work; later calls advance it
and may change its label (e.g. to name the current item). Core functions take
``progress: Progress | None = None`` (None: no progress), and call :func:`report`.
:func:`oswec_ros.commands.progress.progress_bar` turns a rich progress display into one.
"""

from __future__ import annotations

from typing import Callable, Optional

Progress = Callable[[int, Optional[int], str], None]


def no_progress(done: int, total: int | None, label: str) -> None:
    """A :data:`Progress` that shows nothing."""


def report(progress: Progress | None, done: int, total: int | None, label: str) -> None:
    """``progress(done, total, label)`` unless ``progress`` is None."""
    if progress is not None:
        progress(done, total, label)
