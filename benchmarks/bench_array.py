"""Benchmark of the array core: the multi-body BEM per frequency and the N-flap time domain.

    .venv/bin/python benchmarks/bench_array.py [--bem-frequencies 30] [--panel-size 0.55] [--skip-bem]

1. A 3-flap row of WEC-Sim's flap (10 m gaps), ~1500 panels per flap and base, every rigid dof
   and the hinges radiated (the database's problems), 30 frequencies + infinite frequency:
   the time per frequency (target: report it).
2. A 5-flap row (1.5 m panels, 30 frequencies, cached), 4000 steps at 0.1 s in a PM sea of 500
   components, one damper per flap: the batch run (median of --repeat runs, setup outside the
   timing, as bench_dynamics.py; target <= 20 ms, printed with the load average when measured),
   the step API per step, and the single flap beside it.
The machine's load average is printed first: the figures scale with it on shared machines.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from oswec_ros.array.layout import FlapArray, row_positions
from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import FlapSimulator
from oswec_ros.dynamics.array_simulator import ArraySimulator
from oswec_ros.hydro import get_array_hydro
from oswec_ros.hydro.bem import run_array_bem
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import irregular_wave

DEVICE = CONFIG_DIR / "devices" / "wecsim_oswec.yaml"
N_STEPS, DT, DAMPING = 4000, 0.1, 1.2e7
TARGET_MS = 20.0  # issue 18: the 5-flap, 4000-step batch run


def device(**hydro):
    dev = load_device(DEVICE)
    return dev.model_copy(update={"hydro": dev.hydro.model_copy(update=hydro)})


def row(dev, count, gap=10.0):
    return FlapArray(f"bench_row{count}", dev, row_positions(dev, count, gap), (dev.pto,) * count)


def wall_times(make, run, repeat):
    """Wall times [s] of ``run(obj)`` over objects made by ``make()`` outside the timing."""
    objs = [make() for _ in range(repeat)]
    times = []
    for obj in objs:
        t0 = time.perf_counter()
        run(obj)
        times.append(time.perf_counter() - t0)
    return times


def median_time(make, run, repeat):
    return statistics.median(wall_times(make, run, repeat))


def bench_bem(panel_size: float, n_omega: int) -> None:
    arr = row(device(panel_size=panel_size, n_omega=n_omega), 3)
    t0 = time.perf_counter()
    _, _, info = run_array_bem(arr, progress=lambda done, total, label: print(
        f"  BEM: {done}/{total} frequencies, {time.perf_counter() - t0:.0f} s", flush=True))
    total = time.perf_counter() - t0
    print(f"3-flap row BEM: {info['nb_panels']} hull panels ({info['nb_panels_per_flap']} per flap and base) "
          f"+ {info['nb_lid_panels']} lid, {3 * 7} radiating dofs + 1 heading, {n_omega} frequencies + inf: "
          f"{info['time_per_frequency_s']:.1f} s per frequency, {total / 60:.1f} min in all")


def bench_time_domain(repeat: int) -> None:
    hydro = get_array_hydro(row(device(panel_size=1.5, n_omega=30), 5),
                            progress=lambda d, n, label: print(f"  5-flap BEM: {d}/{n}", flush=True) if d % 10 == 0 else None)
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=hydro.water_depth, ramp_time=100.0,
                          omega_min=float(hydro.omega[0]), omega_max=float(hydro.omega[-1]))
    ptos = [ImpedanceCommand(damping=DAMPING)] * 5
    first = ArraySimulator(hydro, wave, DT)
    t0 = time.perf_counter()
    first.run(ptos, 10)
    jit = time.perf_counter() - t0
    kernel = first.kernel
    load = os.getloadavg()[0]
    runs = wall_times(lambda: ArraySimulator(hydro, wave, DT, kernel=kernel), lambda s: s.run(ptos, N_STEPS), repeat)
    t_run = statistics.median(runs)
    t_setup = median_time(lambda: None, lambda _: ArraySimulator(hydro, wave, DT, kernel=kernel), repeat)
    sim = ArraySimulator(hydro, wave, DT, kernel=kernel)
    cmds = [ImpedanceCommand(damping=DAMPING)] * 5
    t0 = time.perf_counter()
    for _ in range(N_STEPS):
        sim.step(cmds)
    us_step = 1e6 * (time.perf_counter() - t0) / N_STEPS
    single = hydro.flap(0)
    t_single = median_time(lambda: FlapSimulator(single, wave, DT), lambda s: s.run(ImpedanceCommand(damping=DAMPING), N_STEPS),
                           repeat)
    print(f"5-flap row, {N_STEPS} steps at {DT} s, {wave.omega.size} components, kernel "
          f"{kernel.pitch.shape[0]} samples x 5 x 5:")
    print(f"  batch run {1e3 * t_run:.1f} ms median of {repeat} (min {1e3 * min(runs):.1f} ms; "
          f"{1e6 * t_run / N_STEPS:.2f} us/step) at load {load:.2f}: target <= {TARGET_MS:.0f} ms "
          + ("met" if 1e3 * t_run <= TARGET_MS else "NOT met"))
    print(f"  step API {us_step:.1f} us/step ({1e6 / us_step:.0f} steps/s), setup with a given kernel "
          f"{1e3 * t_setup:.0f} ms, first run in this process {1e3 * jit:.0f} ms")
    print(f"  one flap (FlapSimulator, same kernel length): {1e3 * t_single:.1f} ms")
    short = ArraySimulator(hydro, wave, DT, kernel_duration=30.0).kernel
    t_short = median_time(lambda: ArraySimulator(hydro, wave, DT, kernel=short), lambda s: s.run(ptos, N_STEPS), repeat)
    print(f"  batch run with the kernel cut at 30 s ({short.pitch.shape[0]} samples): {1e3 * t_short:.1f} ms")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bem-frequencies", type=int, default=30, help="fewer for a quicker per-frequency figure")
    p.add_argument("--panel-size", type=float, default=0.55, help="[m]; 0.55 m gives ~1500 panels per flap and base")
    p.add_argument("--skip-bem", action="store_true")
    p.add_argument("--repeat", type=int, default=7)
    args = p.parse_args()
    print("load average (1, 5, 15 min): " + ", ".join(f"{v:.2f}" for v in os.getloadavg())
          + f" on {os.cpu_count()} cores")
    bench_time_domain(args.repeat)
    if not args.skip_bem:
        bench_bem(args.panel_size, args.bem_frequencies)
    print("load average at the end: " + ", ".join(f"{v:.2f}" for v in os.getloadavg()))


if __name__ == "__main__":
    main()
