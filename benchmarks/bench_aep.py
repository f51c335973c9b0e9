"""Benchmark of the AEP engine: simulations per second on 1 and 2 local Dask workers.

    python benchmarks/bench_aep.py [--runs 4000] [--duration 400] [--repeat 3]

Fixed workload: ``--runs`` time-domain runs of ``--duration`` s (dt 0.1 s, 500
components), 20 sea states x seeds, optimal damping, of the cached BEM flap of
``oswec design --site Nowshahr`` (18 m) if it is in the hydro cache, else a
closed-form flap. Measured in the same run, repeats alternating: the runs in
this process without Dask (the baseline), then on a LocalCluster of 1 and of 2
workers (compiled code loaded before timing, cluster start-up not counted).
Also the same runs split in two halves on two plain processes (no Dask): the
machine's own 2-process ceiling, against which Dask's 2 workers are read.
Prints runs/s (also per worker), the 2-worker scaling efficiency T1 / (2 T2),
the Dask overhead (the 1-worker wall time over the serial one, - 1) and the
load average. Targets (issue 19): efficiency >= 90 %, overhead < 5 %.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np


def model(dt: float):
    """The benchmark flap and where it comes from."""
    from oswec_ros.aep.runs import design_model
    from oswec_ros.design import flap_device
    from oswec_ros.hydro.analytic import analytic_hydro
    from oswec_ros.hydro.bemio import read_hinge_h5
    from oswec_ros.hydro.database import cache_paths

    device = flap_device("nowshahr_w18", 8.2, 18.0, rho=1025.0, g=9.81, panel_size=1.0, n_omega=30)
    key, h5, _ = cache_paths(device)
    if h5.is_file():
        return design_model(read_hinge_h5(h5, expected_hash=key), dt), f"cached BEM flap {h5.name}"
    return design_model(analytic_hydro(flap_width=18.0, water_depth=8.2, rho=1025.0), dt), "closed-form flap"


def workload(m, n_runs: int, settings):
    """``n_runs`` tasks: 20 sea states (Hm0 0.75-2.25 m, Te 3.5-6.5 s) x seeds, optimal damping."""
    from oswec_ros.aep.engine import Task

    states = [(h, te / settings.te_over_tp) for h in (0.75, 1.25, 1.75, 2.25, 2.75) for te in (3.5, 4.5, 5.5, 6.5)]
    rows = [(*states[i % len(states)], 1000 + i, np.nan) for i in range(n_runs)]
    return [Task(key=f"run{i}", model=m.name, payload=np.array(r, float)) for i, r in enumerate(rows)]


def serial_runner(m, tasks, settings):
    """The runs in this process, without Dask: returns a callable giving (wall, CPU) [s]."""
    from oswec_ros.aep.runs import forget_sea_figures, simulate_chunk

    payloads = np.stack([t.payload for t in tasks])
    simulate_chunk(m, payloads[:1], settings)  # load the compiled code

    def run():
        forget_sea_figures()  # every repeat a fresh sweep: the sea states' figures computed once in it
        t0, c0 = time.perf_counter(), time.thread_time()
        simulate_chunk(m, payloads, settings)
        return time.perf_counter() - t0, time.thread_time() - c0

    return run


def _plain_worker_init(m, settings) -> None:
    from oswec_ros.aep.runs import simulate_chunk, warm_up

    global _PLAIN
    warm_up()
    _PLAIN = (m, settings, simulate_chunk)


def _plain_half(payloads) -> None:
    from oswec_ros.aep.runs import forget_sea_figures

    m, settings, simulate_chunk = _PLAIN
    forget_sea_figures()
    simulate_chunk(m, payloads, settings)


def plain_pair_runner(pool, tasks):
    """The runs split in two halves on two plain processes (no Dask): returns a callable giving
    the wall time [s]. What two processes get from these two cores at best: Dask's ceiling."""
    payloads = np.stack([t.payload for t in tasks])
    halves = np.array_split(payloads, 2)

    def run():
        t0 = time.perf_counter()
        list(pool.map(_plain_half, halves))
        return time.perf_counter() - t0

    return run


def dask_runner(engine, m, tasks, settings):
    """The runs on ``engine``: returns a callable giving its EngineStats."""
    from oswec_ros.aep.runs import forget_sea_figures, simulate_chunk, warm_up

    engine.run_on_workers(warm_up)

    def run():
        engine.run_on_workers(forget_sea_figures)
        return engine.run(tasks, {m.name: m}, simulate_chunk, args=(settings,)).stats

    return run


def main(argv=None) -> None:
    import os
    import statistics

    from oswec_ros.aep.engine import Engine
    from oswec_ros.aep.settings import AepSettings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=4000)
    parser.add_argument("--duration", type=float, default=400.0)
    parser.add_argument("--repeat", type=int, default=3, help="alternating repeats (median)")
    args = parser.parse_args(argv)
    load = os.getloadavg()
    settings = AepSettings(duration=args.duration)
    m, source = model(settings.dt)
    tasks = workload(m, args.runs, settings)
    print(f"workload: {args.runs} runs of {args.duration:g} s at dt {settings.dt:g} s "
          f"({settings.n_steps} steps, {settings.n_components} components), {source}; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start on {os.cpu_count()} cores; medians of "
          f"{args.repeat} repeats alternating serial / 1 worker / 2 workers (cluster start-up not counted)")
    serial_times, one, two, pair = [], [], [], []
    with Engine(workers=1) as e1, Engine(workers=2) as e2, \
            ProcessPoolExecutor(2, initializer=_plain_worker_init, initargs=(m, settings)) as pool:
        serial = serial_runner(m, tasks, settings)
        run1, run2 = dask_runner(e1, m, tasks, settings), dask_runner(e2, m, tasks, settings)
        plain = plain_pair_runner(pool, tasks)
        plain()  # both processes started and warm
        for _ in range(args.repeat):
            serial_times.append(serial())
            one.append(run1())
            two.append(run2())
            pair.append(plain())
    wall_serial = statistics.median(w for w, _ in serial_times)
    cpu_serial = statistics.median(c for _, c in serial_times)
    s1 = sorted(one, key=lambda s: s.wall_time)[len(one) // 2]
    s2 = sorted(two, key=lambda s: s.wall_time)[len(two) // 2]
    print(f"{'':18s}{'wall [s]':>9s}{'runs/s':>8s}{'per worker':>11s}{'chunks':>7s}{'run [ms]':>10s}"
          f"{'CPU [ms]':>10s}{'not computing':>15s}")
    print(f"{'serial, no Dask':18s}{wall_serial:9.2f}{args.runs / wall_serial:8.1f}{args.runs / wall_serial:11.1f}"
          f"{'':>7s}{1e3 * wall_serial / args.runs:10.2f}{1e3 * cpu_serial / args.runs:10.2f}")
    for label, s in (("Dask, 1 worker", s1), ("Dask, 2 workers", s2)):
        print(f"{label:18s}{s.wall_time:9.2f}{s.runs_per_second:8.1f}{s.runs_per_second / s.workers:11.1f}"
              f"{s.n_chunks:7d}{1e3 * s.task_time / args.runs:10.2f}{1e3 * s.task_cpu_time / args.runs:10.2f}"
              f"{100 * s.overhead_fraction:14.1f}%")
    print("run: wall time of a run inside its task; CPU: its CPU time (lower than the wall time when other "
          "jobs share the cores); not computing: worker time outside the tasks (scheduling, transfers, "
          "idle tail) over the compute time")
    wall_pair = statistics.median(pair)
    print(f"{'2 plain processes':18s}{wall_pair:9.2f}{args.runs / wall_pair:8.1f}{args.runs / wall_pair / 2:11.1f}"
          "   (the runs in two halves, no Dask: what two processes get from these cores)")
    efficiency = s1.wall_time / (2.0 * s2.wall_time)
    overhead = s1.wall_time / wall_serial - 1.0
    paired = [a.wall_time / (2 * b.wall_time) for a, b in zip(one, two)]  # each 2-worker run against the 1-worker one just before
    print(f"2-worker scaling efficiency T1 / (2 T2): {100 * efficiency:.0f} % of the median walls (target >= 90 %); "
          f"each repeat: " + ", ".join(f"{100 * r:.0f} %" for r in paired) + f", median {100 * statistics.median(paired):.0f} %")
    print(f"  the machine's own ceiling, serial / (2 x 2 plain processes): {100 * wall_serial / (2 * wall_pair):.0f} % "
          "(each repeat: " + ", ".join(f"{100 * w / (2 * p):.0f} %" for (w, _), p in zip(serial_times, pair))
          + f"); Dask's 2 workers against the 2 plain processes: {100 * wall_pair / s2.wall_time:.0f} %")
    print(f"Dask overhead, 1 worker against the serial runs: {100 * overhead:.1f} % of the wall time (target < 5 %; "
          "each repeat: " + ", ".join(f"{100 * (a.wall_time / w - 1):.1f} %" for a, (w, _) in zip(one, serial_times))
          + f"); worker time not computing {1e3 * s1.overhead_per_chunk:.1f} ms per chunk (1 worker), "
          f"{1e3 * s2.overhead_per_chunk:.1f} ms (2 workers)")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
