"""Speed of the time-domain core beside its baselines measured in the same run: a plain numpy
Cummins loop (np.dot per step) and scipy.integrate.solve_ivp.

    .venv/bin/python benchmarks/bench_dynamics.py [--repeat 9]

Project side, on the shipped WEC-Sim flap (config/devices/wecsim_oswec.yaml, its shipped hydro
database, its default radiation kernel and PTO) in PM Hs 2.5 m Tp 8 s (500 components), dt 0.1 s:

- ``FlapSimulator.run`` of 4000 steps (excitation synthesis included, setup excluded);
- ``chain.simulate`` end to end (setup, run, summary; the Dataset is built on first use and is
  timed apart), as a whole 400 s call and as the marginal cost per 4000 steps (800 s minus 400 s).

Baselines: the same scheme as a plain numpy loop (the excitation given, np.dot over the kernel per
step, pitch only: what a user writes first); scipy solve_ivp RK45 on the closed-form flap
(:func:`oswec_ros.hydro.analytic.analytic_hydro`), whose kernel is exactly a two-state ODE, so
both integrate the same Cummins equation (its accuracy is printed too).

Timings are medians of repeats that alternate between the contenders, so that a change in the
machine's load hits all of them alike; the 1-minute load average is printed at the start.
Targets (issue 19): end to end <= 1 ms per 4000 steps, >= 10x the numpy loop.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from oswec_ros.chain import simulate
from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS, FlapSimulator, radiation_kernel
from oswec_ros.dynamics.excitation import excitation_source
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.control import Limits, controller_pto, pto_controller
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import irregular_wave, ramp

N_STEPS, DT = 4000, 0.1
ANALYTIC = dict(inertia=5.0e6, added_mass_inf=17.0e6, stiffness=6.44e6, radiation_gain=40.0e6,
                radiation_frequency=1.0, radiation_decay=0.8)
ANALYTIC_DAMPING = 8.0e6
TARGET_MARGINAL, TARGET_RATIO = 1e-3, 10.0  # [s] per 4000 steps, [-] vs the numpy loop (issue 19)


def alternating(contenders: dict, repeat: int) -> dict:
    """(median, min, max, all) wall times [s] of each callable, the repeats alternating between them."""
    times = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, fn in contenders.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (statistics.median(t), min(t), max(t), t) for name, t in times.items()}


def verdict(met: bool) -> str:
    return "met" if met else "NOT met"


def numpy_cummins(hydro, kernel, excitation, damping, n_steps):
    """The trapezoidal Cummins step of oswec_ros.dynamics as a plain numpy loop: linear damper,
    no limits, pitch memory only, np.dot over the kernel each step. Returns the pitch [rad]."""
    m = hydro.inertia_hinge + hydro.added_mass_inf
    stiffness = hydro.hydrostatic_stiffness
    kp = kernel.pitch * DT
    taps = kp.size - 1
    reversed_kernel = kp[:0:-1].copy()
    hist = np.zeros(taps + n_steps)  # velocities in time order, zeros before t = 0
    inertia = 2.0 * m / DT
    alpha = inertia + 0.5 * kp[0] + damping + 0.5 * DT * stiffness
    pitch, rate, acc = 0.0, 0.0, excitation[0] / m
    out = np.empty(n_steps)
    for k in range(n_steps):
        memory = np.dot(reversed_kernel, hist[k:k + taps])
        rate_pred = rate + 0.5 * DT * acc
        pitch_half = pitch + 0.5 * DT * rate
        new_rate = (excitation[k + 1] - memory + inertia * rate_pred - stiffness * pitch_half) / alpha
        pitch, acc, rate = pitch_half + 0.5 * DT * new_rate, (new_rate - rate_pred) * 2.0 / DT, new_rate
        hist[k + taps] = new_rate
        out[k] = pitch
    return out


def solve_ivp_run(hydro, wave, rtol):
    """The closed-form flap as a first-order ODE: y = [theta, theta', x1, x2], radiation
    memory R = alpha x2 with x1' = x2, x2' = -w0^2 x1 - 2 beta x2 + theta'."""
    p = ANALYTIC
    m = p["inertia"] + p["added_mass_inf"]
    phasor = wave.amplitude * np.exp(1j * wave.phase) * hydro.excitation_at(wave.omega)
    omega = wave.omega

    def rhs(t, y):
        exc = ramp(t, wave.ramp_time) * np.real(np.exp(1j * omega * t) @ phasor)
        acc = (exc - p["radiation_gain"] * y[3] - p["stiffness"] * y[0] - ANALYTIC_DAMPING * y[1]) / m
        return [y[1], acc, y[3], -p["radiation_frequency"] ** 2 * y[2] - 2 * p["radiation_decay"] * y[3] + y[1]]

    t_eval = DT * np.arange(1, N_STEPS + 1)
    return lambda: solve_ivp(rhs, (0.0, N_STEPS * DT), [0.0] * 4, t_eval=t_eval, rtol=rtol, atol=1e-12,
                             method="RK45")


def step_api_rate(hydro, wave, law, kernel, n=2000) -> float:
    """Steps/s of FlapSimulator.step with law.command() per step (the twin's path)."""
    sim = FlapSimulator(hydro, wave, DT, kernel=kernel)
    for _ in range(2):  # load the compiled step
        sim.step(law.command(sim.state, wave))
    t0 = time.perf_counter()
    for _ in range(n):
        sim.step(law.command(sim.state, wave))
    return n / (time.perf_counter() - t0)


def device_case():
    dev = load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml")
    hydro = get_hydro(dev)
    wave = irregular_wave(2.5, 8.0, seed=1, water_depth=dev.water_depth, ramp_time=100.0)
    return dev, hydro, wave, controller_pto(*pto_controller(dev.pto), hydro, DT, wave, Limits.of_pto(dev.pto))


def main(repeat: int) -> None:
    load = os.getloadavg()
    dev, hydro, wave, law = device_case()
    kernel = radiation_kernel(hydro, DT)
    simulate(hydro, wave, law, 20.0, DT, kernel=kernel).dataset  # load the compiled code
    excitation = excitation_source(hydro, wave, DT).series(0, N_STEPS + 1)[0]  # the baseline is given it
    damping = law.fixed_command(wave).damping
    sims = []

    def core_run():
        sims.pop().run(law, N_STEPS)

    def make_sims():
        sims.extend(FlapSimulator(hydro, wave, DT, kernel=kernel) for _ in range(repeat))

    make_sims()
    t = alternating({
        "core": core_run,
        "numpy": lambda: numpy_cummins(hydro, kernel, excitation, damping, N_STEPS),
        "simulate_400": lambda: simulate(hydro, wave, law, 400.0, DT, kernel=kernel),
        "simulate_800": lambda: simulate(hydro, wave, law, 800.0, DT, kernel=kernel),
        "dataset": lambda: simulate(hydro, wave, law, 400.0, DT, kernel=kernel).dataset,
    }, repeat)
    # the same repeat's 800 s and 400 s calls ran back to back: their difference is robust to load drift
    marginal = statistics.median(b - a for a, b in zip(t["simulate_400"][3], t["simulate_800"][3]))
    core_pitch = FlapSimulator(hydro, wave, DT, kernel=kernel).run(law, N_STEPS)[:, OUTPUT_FIELDS.index("pitch")]
    numpy_pitch = numpy_cummins(hydro, kernel, excitation, damping, N_STEPS)
    same = np.max(np.abs(core_pitch - numpy_pitch)) / np.max(np.abs(core_pitch))

    ahydro = analytic_hydro(**ANALYTIC)
    awave = irregular_wave(2.5, 8.0, seed=1, water_depth=ahydro.water_depth, ramp_time=100.0)
    asims = []
    ivp_repeat = max(1, repeat // 5)  # seconds per call: few repeats
    asims.extend(FlapSimulator(ahydro, awave, DT) for _ in range(ivp_repeat))
    ta = alternating({"core": lambda: asims.pop().run(ImpedanceCommand(damping=ANALYTIC_DAMPING), N_STEPS),
                      "ivp": solve_ivp_run(ahydro, awave, 1e-8)}, ivp_repeat)
    ivp = solve_ivp_run(ahydro, awave, 1e-8)()
    apitch = FlapSimulator(ahydro, awave, DT).run(ImpedanceCommand(damping=ANALYTIC_DAMPING), N_STEPS)[:, 1]
    accuracy = np.max(np.abs(apitch - ivp.y[0])) / np.max(np.abs(ivp.y[0]))

    def ms(x):
        return f"{1e3 * x[0]:.2f} ms ({1e3 * x[1]:.2f}-{1e3 * x[2]:.2f})"

    print(f"time-domain core, {N_STEPS} steps at dt {DT} s, {dev.name} (shipped hydro, kernel "
          f"{kernel.pitch.size} taps, PTO {law.name}), PM Hs 2.5 m Tp 8 s, {wave.omega.size} components; "
          f"{os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start; "
          f"medians (min-max) of {repeat} alternating repeats")
    print(f"  FlapSimulator.run, 4000 steps:              {ms(t['core'])}")
    print(f"  plain numpy loop (np.dot per step):         {ms(t['numpy'])}   same pitch to {same:.1e}")
    print(f"  -> core vs numpy loop:                      {t['numpy'][0] / t['core'][0]:.1f}x faster")
    print(f"  chain.simulate 400 s end to end:            {ms(t['simulate_400'])} "
          f"(summary; the Dataset on first use: {1e3 * (t['dataset'][0] - t['simulate_400'][0]):.2f} ms more)")
    ratio = t["numpy"][0] / marginal
    print(f"  chain.simulate marginal per 4000 steps:     {1e3 * marginal:.2f} ms (median of 800 s minus 400 s per repeat)   "
          f"target <= {1e3 * TARGET_MARGINAL:g} ms: {verdict(marginal <= TARGET_MARGINAL)}")
    print(f"  -> end to end (marginal) vs numpy loop:     {ratio:.1f}x faster   target >= {TARGET_RATIO:g}x: "
          f"{verdict(ratio >= TARGET_RATIO)}; whole 400 s call {t['numpy'][0] / t['simulate_400'][0]:.1f}x")
    print(f"  closed-form flap: FlapSimulator.run {ms(ta['core'])}, solve_ivp RK45 rtol 1e-8 {ms(ta['ivp'])} "
          f"-> {ta['ivp'][0] / ta['core'][0]:.0f}x; max |pitch - solve_ivp| / max |pitch| = {100 * accuracy:.3f} %")
    print(f"  step API + law.command() per step:          {step_api_rate(hydro, wave, law, kernel):.0f} steps/s")
    print(f"load average at the end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="alternating timed repeats (median)")
    main(parser.parse_args().repeat)
