"""Speed of the time-domain core: a 4000-step run (400 s at dt = 0.1 s) and the step API,
beside scipy.integrate.solve_ivp on the same equations in the same run.

    PYTHONPATH=. python benchmarks/bench_dynamics.py [--repeat 7]

The hydro data are :func:`oswec_ros.hydro.analytic.analytic_hydro`, whose radiation
kernel is exactly a two-state ODE, so solve_ivp integrates literally the same
Cummins equation (flap + 2 radiation states, same excitation, same PTO). The
Cummins kernel is timed twice: trimmed where K decays (the default) and padded
to 60 s, the length of a real BEM kernel. Figures are medians over repeats on a
shared machine; the targets are <= 10 ms per 4000-step run and >= 50x solve_ivp.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from rich.console import Console
from rich.table import Table
from scipy.integrate import solve_ivp

from oswec_ros.chain import simulate
from oswec_ros.dynamics import FlapSimulator, radiation_kernel
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.pto import LinearDamper, ImpedanceCommand
from oswec_ros.waves import irregular_wave, ramp

N_STEPS, DT, DAMPING = 4000, 0.1, 8.0e6
PARAMS = dict(inertia=5.0e6, added_mass_inf=17.0e6, stiffness=6.44e6, radiation_gain=40.0e6,
              radiation_frequency=1.0, radiation_decay=0.8)


def timed(fn, repeat):
    """Median wall time [s] of ``fn()`` over ``repeat`` calls, and its last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def cummins_run(hydro, wave, kernel, radiation="convolution"):
    """Setup outside the timing: the excitation's first chunk and the kernel are ready."""
    sims = []

    def make():
        sims.append(FlapSimulator(hydro, wave, DT, kernel=kernel, radiation=radiation))

    def run():
        return sims.pop().run(LinearDamper(DAMPING), N_STEPS)

    return make, run


def solve_ivp_run(hydro, wave, rtol):
    """The same equations as a first-order ODE: y = [theta, theta', x1, x2], radiation
    memory R = alpha x2 with x1' = x2, x2' = -w0^2 x1 - 2 beta x2 + theta'."""
    p = PARAMS
    m = p["inertia"] + p["added_mass_inf"]
    phasor = wave.amplitude * np.exp(1j * wave.phase) * hydro.excitation_at(wave.omega)
    omega = wave.omega

    def rhs(t, y):
        exc = ramp(t, wave.ramp_time) * np.real(np.exp(1j * omega * t) @ phasor)
        memory = p["radiation_gain"] * y[3]
        acc = (exc - memory - p["stiffness"] * y[0] - DAMPING * y[1]) / m
        return [y[1], acc, y[3], -p["radiation_frequency"] ** 2 * y[2] - 2 * p["radiation_decay"] * y[3] + y[1]]

    t_eval = DT * np.arange(1, N_STEPS + 1)
    return lambda: solve_ivp(rhs, (0.0, N_STEPS * DT), [0.0] * 4, t_eval=t_eval, rtol=rtol,
                             atol=1e-12, method="RK45")


def step_api(hydro, wave, with_law: bool, n=4000):
    sim = FlapSimulator(hydro, wave, DT)
    law, cmd = LinearDamper(DAMPING), ImpedanceCommand(damping=DAMPING)
    t0 = time.perf_counter()
    if with_law:
        for _ in range(n):
            sim.step(law.command(sim.output, wave))
    else:
        for _ in range(n):
            sim.step(cmd)
    return (time.perf_counter() - t0) / n


def main(repeat: int) -> None:
    hydro = analytic_hydro(**PARAMS)
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=hydro.water_depth, ramp_time=100.0)  # 500 components
    t0 = time.perf_counter()
    FlapSimulator(hydro, wave, DT).run(LinearDamper(DAMPING), 10)  # load/compile the numba kernels
    jit = time.perf_counter() - t0

    results = {}
    kernels = {"trimmed": radiation_kernel(hydro, DT), "60 s": radiation_kernel(hydro, DT, 60.0, rel_tol=0.0)}
    for label, kernel in kernels.items():
        make, run = cummins_run(hydro, wave, kernel)
        for _ in range(repeat):
            make()
        results[label] = (*timed(run, repeat), kernel.pitch.size)
    make, run = cummins_run(hydro, wave, kernels["trimmed"], "state_space")
    for _ in range(repeat):
        make()
    t_ss, rows_ss = timed(run, repeat)
    t_setup, _ = timed(lambda: FlapSimulator(hydro, wave, DT), repeat)
    t_simulate, _ = timed(lambda: simulate(hydro, wave, LinearDamper(DAMPING), N_STEPS * DT, DT), repeat)
    t_ivp, ivp = timed(solve_ivp_run(hydro, wave, 1e-8), max(1, repeat // 3))
    t_ivp_loose, _ = timed(solve_ivp_run(hydro, wave, 1e-4), max(1, repeat // 3))
    us_step = 1e6 * min(step_api(hydro, wave, False) for _ in range(3))
    us_step_law = 1e6 * min(step_api(hydro, wave, True) for _ in range(3))

    pitch = results["trimmed"][1][:, 1]
    accuracy = np.max(np.abs(pitch - ivp.y[0])) / np.max(np.abs(ivp.y[0]))
    t_run = results["trimmed"][0]

    table = Table(title=f"time-domain core: {N_STEPS} steps, dt = {DT} s, PM Hs 2.5 m Tp 8 s, "
                        f"{wave.omega.size} components", show_header=True)
    for col in ("what", "figure", "target"):
        table.add_column(col)
    for label, (t, _, n) in results.items():
        table.add_row(f"Cummins batch run, kernel {label} ({n} samples)",
                      f"{1e3 * t:.2f} ms ({1e6 * t / N_STEPS:.2f} us/step)", "<= 10 ms")
    table.add_row("batch run, state-space radiation (order 2 + 2)", f"{1e3 * t_ss:.2f} ms", "")
    table.add_row("solve_ivp RK45 rtol 1e-8, same equations", f"{1e3 * t_ivp:.0f} ms", "")
    table.add_row("solve_ivp RK45 rtol 1e-4", f"{1e3 * t_ivp_loose:.0f} ms", "")
    table.add_row("speed-up vs solve_ivp (rtol 1e-8 / 1e-4)",
                  f"{t_ivp / t_run:.0f}x / {t_ivp_loose / t_run:.0f}x", ">= 50x")
    table.add_row("max |pitch - solve_ivp| / max |pitch|", f"{100 * accuracy:.3f} %", "")
    accuracy_ss = np.max(np.abs(rows_ss[:, 1] - ivp.y[0])) / np.max(np.abs(ivp.y[0]))
    table.add_row("same, state-space radiation", f"{100 * accuracy_ss:.3f} %", "")
    table.add_row("step API, fixed ImpedanceCommand", f"{us_step:.1f} us/step ({1e6 / us_step:.0f} steps/s)",
                  ">= 2000 steps/s")
    table.add_row("step API + law.command() per step", f"{us_step_law:.1f} us/step", "")
    table.add_row("FlapSimulator setup (kernel + first excitation chunk)", f"{1e3 * t_setup:.0f} ms", "")
    table.add_row("simulate() end to end (setup, run, dataset, summary)", f"{1e3 * t_simulate:.0f} ms", "")
    table.add_row("first run in this process (numba cache load)", f"{1e3 * jit:.0f} ms", "")
    Console().print(table)
    ok = t_run <= 0.010 and t_ivp / t_run >= 50
    Console().print(f"targets {'met' if ok else 'NOT met'}: 4000-step run {1e3 * t_run:.2f} ms, "
                    f"{t_ivp / t_run:.0f}x faster than solve_ivp")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timed repeats (median)")
    main(parser.parse_args().repeat)
