"""Benchmark of the AEP engine: simulations per second on 1 and 2 local Dask workers.

    python benchmarks/bench_aep.py [--runs 200] [--duration 400]

Fixed workload: ``--runs`` time-domain runs of ``--duration`` s (dt 0.1 s, 500
components), 20 sea states x seeds, optimal damping, of the cached BEM flap of
``oswec design --site Nowshahr`` (18 m) if it is in the hydro cache, else a
closed-form flap. Measured: the same runs in this process without Dask
(serial), then on a LocalCluster of 1 and of 2 workers (compiled code loaded
before timing, cluster start-up not counted). Prints runs/s, the 2-worker
scaling efficiency T1 / (2 T2), and the Dask overhead per task: the 1-worker
wall time above the serial time, per chunk, also as a share of a chunk's
compute time. Targets: efficiency >= 80 %, overhead < 5 %.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def model(dt: float):
    """The benchmark flap and where it comes from."""
    from oswec_ros.aep.sweep import design_model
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


def timed_serial(m, tasks, settings) -> tuple[float, float]:
    """Wall and CPU time [s] of the runs in this process, without Dask."""
    from oswec_ros.aep.sweep import simulate_chunk

    simulate_chunk(m, tasks[0].payload[None, :], settings)  # load the compiled code
    t0, c0 = time.perf_counter(), time.thread_time()
    simulate_chunk(m, np.stack([t.payload for t in tasks]), settings)
    return time.perf_counter() - t0, time.thread_time() - c0


def timed_dask(m, tasks, settings, workers: int):
    from oswec_ros.aep.engine import Engine
    from oswec_ros.aep.sweep import simulate_chunk, warm_up

    with Engine(workers=workers) as engine:
        engine.run_on_workers(warm_up)
        outcome = engine.run(tasks, {m.name: m}, simulate_chunk, args=(settings,))
    return outcome.stats


def main(argv=None) -> None:
    import os

    from oswec_ros.aep.sweep import AepSettings

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--duration", type=float, default=400.0)
    args = parser.parse_args(argv)
    settings = AepSettings(duration=args.duration)
    m, source = model(settings.dt)
    tasks = workload(m, args.runs, settings)
    print(f"workload: {args.runs} runs of {args.duration:g} s at dt {settings.dt:g} s "
          f"({settings.n_steps} steps, {settings.n_components} components), {source}")
    load = os.getloadavg()[0]
    serial, serial_cpu = timed_serial(m, tasks, settings)
    one = timed_dask(m, tasks, settings, 1)
    two = timed_dask(m, tasks, settings, 2)
    print(f"load average (1 min) {load:.1f} before, {os.getloadavg()[0]:.1f} after, on {os.cpu_count()} cores")
    print(f"{'':18s}{'wall [s]':>9s}{'runs/s':>8s}{'chunks':>7s}{'run [ms]':>10s}{'CPU [ms]':>10s}"
          f"{'not computing':>15s}")
    print(f"{'serial, no Dask':18s}{serial:9.2f}{args.runs / serial:8.1f}{'':>7s}{1e3 * serial / args.runs:10.1f}"
          f"{1e3 * serial_cpu / args.runs:10.1f}")
    for label, s in (("Dask, 1 worker", one), ("Dask, 2 workers", two)):
        print(f"{label:18s}{s.wall_time:9.2f}{s.runs_per_second:8.1f}{s.n_chunks:7d}"
              f"{1e3 * s.task_time / args.runs:10.1f}{1e3 * s.task_cpu_time / args.runs:10.1f}"
              f"{100 * s.overhead_fraction:14.1f}%")
    print("run: wall time of a run inside its task; CPU: its CPU time (lower than the wall time when other "
          "jobs share the cores); not computing: worker time outside the tasks (scheduling, transfers, "
          "idle tail) over the compute time")
    efficiency = one.wall_time / (2.0 * two.wall_time)
    cpu_bound = (one.task_cpu_time / one.task_time) / (two.task_cpu_time / two.task_time)
    overhead = (one.wall_time - serial) / one.n_chunks
    print(f"2-worker scaling efficiency T1 / (2 T2): {100 * efficiency:.0f} % (target >= 80 %); a run got "
          f"{cpu_bound:.2f}x more CPU per wall second on 1 worker than on 2")
    print(f"Dask overhead per task (1 worker, wall - serial): {1e3 * overhead:.1f} ms per chunk of "
          f"{args.runs / one.n_chunks:.1f} runs = {100 * overhead * one.n_chunks / one.task_time:.1f} % of the "
          f"compute (target < 5 %); worker time not computing: {1e3 * one.overhead_per_chunk:.1f} ms per chunk "
          f"(1 worker), {1e3 * two.overhead_per_chunk:.1f} ms (2 workers)")


if __name__ == "__main__":
    main()
