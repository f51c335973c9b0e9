"""The distributed engine: independent chunks of work on Dask (dask.distributed).

:class:`Engine` is a context manager holding a ``distributed.Client``:

- by default on a :class:`distributed.LocalCluster` of ``workers`` single-threaded
  worker processes (default: one per core). Everything it serves binds 127.0.0.1
  (scheduler, workers, nannies; the dashboard on a free loopback port);
- with ``scheduler="tcp://HOST:PORT"`` (or the environment variable
  :data:`SCHEDULER_ENV`) on an existing cluster, with no other change. An
  unreachable scheduler raises :class:`EngineError` after ``connect_timeout``.

:meth:`Engine.run` ships each model (e.g. a flap's hydro database) to the cluster
once, as a task of its own so that the scheduler can recompute it if the worker
holding it dies, then submits the :class:`Task` s in chunks (one Dask task each,
sized so that scheduling stays a small part of the work), which depend on it.
Chunks come back as they complete; each is written to a :class:`ChunkStore`
before the next is taken, and tasks are keyed by what determines their result,
so an interrupted run resumes from the finished chunks (whatever the cluster size).
A worker that dies mid-run has its tasks rescheduled by Dask on the others
(up to ``distributed.scheduler.allowed-failures`` times per task).
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..progress import Progress, report

SCHEDULER_ENV = "OSWEC_DASK_SCHEDULER"
LOOPBACK = "127.0.0.1"


class EngineError(RuntimeError):
    """The cluster cannot be reached or used, or a task failed."""


@dataclass(frozen=True)
class Task:
    """One unit of work: ``payload`` (a row of numbers) for the model named ``model``.

    ``key`` identifies its result: a hash of everything that determines it, so a
    stored result is reused whatever the grouping into chunks or the cluster size.
    """

    key: str
    model: str
    payload: np.ndarray


class ChunkStore:
    """Finished chunks as ``<directory>/<hash>.npz`` holding their task ``keys`` and result ``values``."""

    def __init__(self, directory):
        self.directory = Path(directory)

    def load_all(self) -> dict[str, np.ndarray]:
        """Result row of every stored task by key (unreadable files are skipped: recomputed)."""
        out = {}
        for path in sorted(self.directory.glob("*.npz")):
            try:
                with np.load(path, allow_pickle=False) as f:
                    out.update(zip(f["keys"].tolist(), f["values"]))
            except (OSError, ValueError, KeyError):
                continue
        return out

    def save(self, keys: list[str], values: np.ndarray) -> None:
        """Store one chunk (written to a temporary file, then renamed: never half a file)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        name = hashlib.sha256("".join(keys).encode()).hexdigest()[:32]
        tmp = self.directory / f".{name}.tmp.npz"
        np.savez(tmp, keys=np.array(keys), values=np.asarray(values))
        os.replace(tmp, self.directory / f"{name}.npz")


@dataclass
class EngineStats:
    """Figures of one :meth:`Engine.run` (times in seconds)."""

    workers: int
    n_tasks: int = 0
    resumed: int = 0         # tasks whose result came from the store
    n_chunks: int = 0        # Dask tasks submitted
    wall_time: float = 0.0   # from the first submission to the last result [s]
    task_time: float = 0.0   # sum of the chunks' own compute times, in the workers [s]
    task_cpu_time: float = 0.0  # the CPU time of the same (below task_time when the cores are shared) [s]

    @property
    def computed(self) -> int:
        return self.n_tasks - self.resumed

    @property
    def runs_per_second(self) -> float:
        return self.computed / self.wall_time if self.wall_time > 0 else math.nan

    @property
    def overhead_per_chunk(self) -> float:
        """Worker time not spent computing, per chunk [s] (scheduling, transfers, the idle tail)."""
        if self.n_chunks == 0:
            return math.nan
        return max(0.0, self.workers * self.wall_time - self.task_time) / self.n_chunks

    @property
    def overhead_fraction(self) -> float:
        """:attr:`overhead_per_chunk` over the mean compute time of a chunk [-]."""
        return self.overhead_per_chunk * self.n_chunks / self.task_time if self.task_time > 0 else math.nan

    def summary(self) -> str:
        text = (f"{self.computed:,} runs in {self.n_chunks} chunks on {self.workers} workers "
                f"in {self.wall_time:.1f} s ({self.runs_per_second:.1f} runs/s)")
        if self.resumed:
            text += f"; {self.resumed:,} runs resumed from finished chunks"
        return text


@dataclass
class RunOutcome:
    """Result row of every task by key, and the run's figures."""

    results: dict[str, np.ndarray] = field(default_factory=dict)
    stats: EngineStats | None = None


def _identity(obj):
    return obj


def _timed(fn: Callable, model, payload, args: tuple):
    t0, c0 = time.perf_counter(), time.thread_time()
    values = fn(model, payload, *args)
    return np.asarray(values), time.perf_counter() - t0, time.thread_time() - c0


MAX_CHUNK = 500  # tasks per chunk at most (a few seconds of runs): progress and resume stay useful
RUNS_LABEL = "simulations (runs)"


def make_chunks(tasks: list[Task], n_workers: int, size: int | None = None) -> list[list[Task]]:
    """Consecutive tasks of one model per chunk, in order.

    With ``size`` None the chunks shrink as the work is handed out (guided
    self-scheduling): each takes 1/(4 workers) of what remains, between
    :data:`MAX_CHUNK` and 1/(256 workers) of the whole. Dask starts them in
    submission order, so the few large chunks keep the per-task overhead small
    (a run takes milliseconds, a task ~2 ms more) and the small last ones keep the
    workers' finishing times close. 1/(4 workers), not the textbook 1/(2 workers):
    a Dask worker holds a queued chunk beside the running one, so it has two in
    hand when the queue drains (traced, 4000 runs on 2 workers: with 1/(2 workers)
    one worker finished 80-140 ms after the other, with 1/(4 workers) 4-12 ms).
    """
    smallest = max(1, math.ceil(len(tasks) / (256 * n_workers)))
    chunks, start = [], 0
    while start < len(tasks):
        remaining = len(tasks) - start
        n = size or min(MAX_CHUNK, max(smallest, math.ceil(remaining / (4 * n_workers))))
        group = tasks[start:start + n]
        stop = next((i for i, t in enumerate(group) if t.model != group[0].model), len(group))  # one model
        chunks.append(tasks[start:start + stop])
        start += stop
    return chunks


class Engine:
    """A Dask client for :meth:`run`: a LocalCluster (default) or an existing scheduler.

    ``workers``: local worker processes (default: the number of cores);
    ``scheduler``: address of an existing scheduler (default: ``$OSWEC_DASK_SCHEDULER``
    unless ``workers`` is given); ``connect_timeout`` [s].
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *,
                 connect_timeout: float = 5.0):
        if workers is not None and scheduler:
            raise EngineError("give either a number of local workers or a scheduler address, not both")
        if workers is not None and workers < 1:
            raise EngineError(f"the number of workers must be >= 1, got {workers}")
        self.scheduler = scheduler or (os.environ.get(SCHEDULER_ENV) if workers is None else None) or None
        self.workers = workers or (None if self.scheduler else os.cpu_count() or 1)
        self.connect_timeout = float(connect_timeout)
        self.client = None
        self._cluster = None

    # -- connection
    def __enter__(self) -> "Engine":
        from distributed import Client

        if self.scheduler:
            self.client = self._connect()
        else:
            self._cluster = self._local_cluster()
            self.client = Client(self._cluster, set_as_default=False)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()
        self.client = self._cluster = None

    def _connect(self):
        from distributed import Client

        where = f"the Dask scheduler at {self.scheduler}"
        try:
            client = Client(self.scheduler, timeout=self.connect_timeout, set_as_default=False)
        except (OSError, TimeoutError) as e:
            raise EngineError(f"cannot reach {where} within {self.connect_timeout:g} s ({e}); check the "
                              f"address, or drop --scheduler (and unset {SCHEDULER_ENV}) to run on a "
                              "local cluster") from None
        except (ValueError, TypeError) as e:
            raise EngineError(f"bad scheduler address {self.scheduler!r} ({e}); expected tcp://HOST:PORT") from None
        try:
            client.wait_for_workers(1, timeout=self.connect_timeout)
        except TimeoutError:
            client.close()
            raise EngineError(f"{where} has no workers (waited {self.connect_timeout:g} s)") from None
        return client

    def _local_cluster(self):
        import dask
        from distributed import LocalCluster

        # the workers' statistical profiler samples the computing thread every 10 ms, taking the GIL:
        # measured 15 % of a run's wall time with 2 workers on 2 cores; nobody reads its profiles here.
        # Dask's MALLOC_TRIM_THRESHOLD_ (64 kB) makes glibc hand the runs' temporaries back to the
        # kernel and fault them in again: 8-15 % per run measured; these workers live for one sweep.
        # Its periodic callbacks (the event loops' 20 ms tick, the memory and system monitors, work
        # stealing) took 4 % of the 2 cores with the cluster idle (measured: 0.24 s of CPU in 3 s, 0.04 s
        # with these intervals), preempting the workers; nothing here reads their figures that often.
        environ = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()
                   if k != "MALLOC_TRIM_THRESHOLD_"}
        with dask.config.set({"distributed.worker.profile.enabled": False,
                              "distributed.nanny.pre-spawn-environ": environ,
                              "distributed.admin.tick.interval": "1s",
                              "distributed.worker.memory.monitor-interval": "1s",
                              "distributed.admin.system-monitor.interval": "5s",
                              "distributed.scheduler.work-stealing-interval": "1s"}):
            return LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                                dashboard_address=f"{LOOPBACK}:0", silence_logs=logging.ERROR)

    @property
    def n_workers(self) -> int:
        """Task slots of the cluster (worker threads)."""
        return sum(w["nthreads"] for w in self.client.scheduler_info()["workers"].values())

    @property
    def description(self) -> str:
        where = f"scheduler {self.scheduler}" if self.scheduler else f"local cluster on {LOOPBACK}"
        return f"{self.n_workers} workers, {where}"

    # -- work
    def run_on_workers(self, fn: Callable) -> None:
        """Call ``fn()`` once on every worker (e.g. to load compiled code before timing)."""
        self.client.run(fn)

    def run(self, tasks: list[Task], models: dict[str, Any], fn: Callable, *, args: tuple = (),
            chunk_tasks: int | None = None, store: ChunkStore | None = None, progress: Progress | None = None,
            on_chunk: Callable[[int, int], None] | None = None) -> RunOutcome:
        """Compute ``fn(models[model], payloads, *args)`` over chunks of the tasks.

        ``fn`` gets the stacked payloads of a chunk's tasks (one model) and returns
        one result row per task. Tasks whose key is in ``store`` are not computed.
        ``chunk_tasks`` tasks per chunk (default: shrinking chunks, :func:`make_chunks`).
        Each chunk is stored as it completes, then ``on_chunk(done, total)`` is
        called (an exception there stops the run; stored chunks stay). ``progress``
        (:mod:`oswec_ros.progress`): the tasks done, the resumed ones included. Raises
        :class:`EngineError` if a task fails.
        """
        if self.client is None:
            raise EngineError("the engine is not started: use it as a context manager")
        if len({t.key for t in tasks}) != len(tasks):
            raise EngineError("task keys must be unique")
        stored = store.load_all() if store is not None else {}
        outcome = RunOutcome(results={t.key: stored[t.key] for t in tasks if t.key in stored})
        todo = [t for t in tasks if t.key not in stored]
        stats = outcome.stats = EngineStats(workers=self.n_workers, n_tasks=len(tasks),
                                            resumed=len(outcome.results))
        chunks = make_chunks(todo, stats.workers, chunk_tasks)
        stats.n_chunks = len(chunks)
        report(progress, stats.resumed, stats.n_tasks, RUNS_LABEL)
        self._compute(chunks, models, fn, args, store, outcome, progress, on_chunk)
        return outcome

    def _compute(self, chunks, models, fn, args, store, outcome, progress, on_chunk) -> None:
        from distributed import as_completed

        if not chunks:
            return
        stats = outcome.stats
        t0 = time.perf_counter()
        shipped = {name: self.client.submit(_identity, models[name], pure=False)
                   for name in sorted({c[0].model for c in chunks})}
        futures = {self.client.submit(_timed, fn, shipped[c[0].model], np.stack([t.payload for t in c]), args,
                                      pure=False): c for c in chunks}
        done = stats.resumed
        try:
            for future in as_completed(futures, loop=self.client.loop):
                chunk = futures[future]
                values, seconds, cpu_seconds = self._result(future, chunk)
                keys = [t.key for t in chunk]
                if store is not None:
                    store.save(keys, values)
                outcome.results.update(zip(keys, values))
                stats.task_time += seconds
                stats.task_cpu_time += cpu_seconds
                done += len(chunk)
                report(progress, done, stats.n_tasks, RUNS_LABEL)
                if on_chunk is not None:
                    on_chunk(done, stats.n_tasks)
        finally:
            stats.wall_time = time.perf_counter() - t0
            self.client.cancel(list(futures) + list(shipped.values()))

    @staticmethod
    def _result(future, chunk: list[Task]):
        try:
            values, seconds, cpu_seconds = future.result()
        except Exception as e:  # the task's own exception, re-raised by Dask
            raise EngineError(f"a chunk of {len(chunk)} tasks of model {chunk[0].model} failed: "
                              f"{type(e).__name__}: {e}") from e
        if len(values) != len(chunk):
            raise EngineError(f"a chunk of {len(chunk)} tasks returned {len(values)} results")
        return values, seconds, cpu_seconds
