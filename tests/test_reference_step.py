"""The compiled time step against a plain numpy reference of the scheme (docs/dynamics.md, "The scheme").

The reference is the equations written out for N flaps (N = 1: the single flap), with no call into
the compiled kernels: M theta'' + int_0^t K(t - tau) theta'(tau) dtau + C_h theta = M_exc + M_pto
- d theta' |theta'| (M = diag(I_h) + A_inf); Newmark average acceleration; the memory by the
trapezoid on the step grid (lag 0 implicit, weight 1/2; the sample at t = 0 weight 1/2; at rest
before; lags past the kernel's end dropped); the PTO law clip(-(c theta' + k theta) + u0, +-limit)
at both ends of the step, a new command changing theta'' at t_k; each step solved by Newton with
numpy.linalg.solve (saturation and drag included, to 1e-14); the excitation as the direct sum
ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j)). Inputs, not re-derived: K(m dt) and the hydro.
Every output column of FlapSimulator.run / .step and ArraySimulator.run / .step must match to 1e-10
of its largest value (per flap), on every shipped device and the analytic flap.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.array.layout import load_array
from oswec_ros.config import CONFIG_DIR, WaveSpec, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS, FlapMotion, FlapSimulator, radiation_kernel
from oswec_ros.dynamics.array_simulator import ArraySimulator
from oswec_ros.dynamics.radiation import ArrayKernel, array_radiation_kernel
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.hydro.coefficients import ArrayHydro
from oswec_ros.hydro.database import array_cache_paths, cache_key, get_array_hydro, shipped_paths
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import ramp, wave_field

DT = 0.1
TOL = 1e-10
IMPLICIT_WEIGHT = 0.5  # trapezoid weight of the memory's lag 0 (the unknown end speed)
FIRST_WEIGHT = 0.5  # trapezoid weight of the memory's sample at t = 0
NEWTON_TOL = 1e-14
COL = {name: i for i, name in enumerate(OUTPUT_FIELDS)}
DEVICES = [p.stem for p in sorted((CONFIG_DIR / "devices").glob("*.yaml"))] + ["analytic"]
ARRAY_FILES = sorted((CONFIG_DIR / "devices" / "arrays").glob("*.yaml"))
_NO_USER_CACHE = Path(tempfile.mkdtemp(prefix="oswec-no-cache-"))  # the shipped databases, not a user's BEM


# ----------------------------------------------------------------------- the reference
@dataclasses.dataclass(frozen=True)
class Plant:
    """The Cummins equation of N flaps, SI; matrices [i, j]: load on flap i from the motion of flap j."""

    dt: float
    inertia: np.ndarray  # (N,) I_h about the hinge
    mass: np.ndarray  # (N, N) diag(I_h) + A_inf
    mass_surge: np.ndarray  # (N, N) surge A_inf
    stiffness: np.ndarray  # (N,) C_h
    drag: np.ndarray  # (N,) d
    kernel: np.ndarray  # (L, N, N) K_ij(m dt), pitch moment
    kernel_surge: np.ndarray  # (L, N, N) surge force
    lever: np.ndarray  # (N,) lever arm of the wave loads (PTO / drag torque -> surge force)
    top: np.ndarray  # (N,) hinge to flap top


def lever_arm(h) -> float:
    """The excitation's centre of pressure above the hinge, |sum X conj(X_s)| / sum |X_s|^2 [m]."""
    return float(abs(np.sum(h.excitation * np.conj(h.excitation_surge))) / np.sum(np.abs(h.excitation_surge) ** 2))


def flap_plant(h, kernel, drag=0.0) -> Plant:
    """The single flap: the N = 1 plant."""
    return array_plant(ArrayHydro.from_hinge(h), ArrayKernel(kernel.dt, kernel.pitch[:, None, None],
                                                             kernel.surge[:, None, None]), drag)


def array_plant(ah: ArrayHydro, kernel, drag) -> Plant:
    n = ah.n_flaps
    return Plant(kernel.dt, ah.inertia_hinge, np.diag(ah.inertia_hinge) + ah.added_mass_inf, ah.added_mass_surge_inf,
                 ah.hydrostatic_stiffness, np.broadcast_to(np.asarray(drag, float), (n,)), kernel.pitch, kernel.surge,
                 np.array([lever_arm(ah.flap(i)) for i in range(n)]), np.full(n, ah.flap_top_z - ah.hinge_z))


def excitation(hydros, wave, n):
    """(pitch [N m], surge [N]) (n, N) at t_k = k dt: ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j))."""
    t = DT * np.arange(n)
    carrier = wave.amplitude * np.exp(1j * (np.outer(t, wave.omega) + wave.phase))
    return tuple(ramp(t, wave.ramp_time)[:, None] * np.column_stack(
        [(carrier @ h.excitation_at(wave.omega, wave.direction, surge=surge)).real for h in hydros])
        for surge in (False, True))


def gains(cmds):
    """(c, k, u0, limit) arrays, one value per flap."""
    return tuple(np.array([getattr(x, g) for x in cmds]) for g in ("damping", "stiffness", "torque_offset",
                                                                   "torque_limit"))


def pto_torque(law, th, v):
    """clip(-(c theta' + k theta) + u0, -limit, +limit) per flap, and its side: +-1 clipped, 0 not."""
    c, k, u0, lim = law
    free = -(c * v + k * th) + u0
    return np.minimum(np.maximum(free, -lim), lim), np.sign(free) * (abs(free) >= lim)


def memory(kernel, w, k):
    """The trapezoid memory at t_k but for its implicit lag-0 term: dt sum_{m=1}^{L-1} K(m dt) w_{k-m}, with
    w the pitch rates on the grid, the first one weighted FIRST_WEIGHT (and 0 before t = 0)."""
    m = min(kernel.shape[0] - 1, k)
    return DT * np.einsum("mij,mj->i", kernel[1:m + 1], w[k - 1::-1][:m])


def solve(a, b):
    """a^-1 b (numpy.linalg.solve; one flap: the quotient, the same number without its overhead)."""
    return b / a[0, 0] if a.shape == (1, 1) else np.linalg.solve(a, b)


def step(plant: Plant, state, law, f, hp):
    """t_k -> t_{k+1} from state = (theta, theta', theta'', M_pto) at t_k, excitation f and known
    memory hp at t_{k+1}: Newton on the equation of motion at t_{k+1} in theta'_{k+1}."""
    dt, m, cst, d = plant.dt, plant.mass, plant.stiffness, plant.drag
    th, v, a, p = state
    a = a + solve(m, pto_torque(law, th, v)[0] - p)  # the new command acts from t_k: theta'' jumps
    r0 = IMPLICIT_WEIGHT * dt * plant.kernel[0]
    slope = law[0] + 0.5 * dt * law[1]  # -d M_pto / d theta'_{k+1} where not clipped

    def newmark(v1):  # average acceleration: theta_{k+1}, theta''_{k+1}
        return th + 0.5 * dt * (v + v1), (v1 - v) * 2.0 / dt - a

    v1 = v + dt * a
    th1, a1 = newmark(v1)
    torque, side = pto_torque(law, th1, v1)
    scale = abs(v).max() + dt * abs(a).max()  # of the step's speeds (theta'_{k+1} may cross 0)
    linear = not np.any(d)
    for _ in range(50):
        residual = m @ a1 + r0 @ v1 + hp + cst * th1 + d * v1 * np.abs(v1) - f - torque
        jacobian = 2.0 * m / dt + r0 + np.diag(0.5 * dt * cst + 2.0 * d * np.abs(v1) + (side == 0) * slope)
        dv = solve(jacobian, -residual)
        v1 = v1 + dv
        th1, a1 = newmark(v1)
        was = side
        torque, side = pto_torque(law, th1, v1)
        if linear and np.array_equal(side, was):
            break  # no drag and the torque on the same side: linear between the two guesses, this is the root
        if abs(dv).max() <= NEWTON_TOL * (scale + abs(v1).max()):
            break
    else:
        raise AssertionError("the reference step did not converge")
    return th1, v1, a1, torque


def output_rows(plant: Plant, th, v, a, p, f, fs, mem, mem_s):
    """The rows (OUTPUT_FIELDS) of every time and flap from arrays (time, flap): loads on the flap
    [N m] / [N], power -M_pto theta' [W]."""
    t = DT * np.arange(th.shape[0])[:, None] + 0.0 * th
    drag = -plant.drag * v * np.abs(v)
    torques = [f, -mem, -a @ (plant.mass - np.diag(plant.inertia)).T, -plant.stiffness * th, drag, p]
    forces = [fs, -mem_s, -a @ plant.mass_surge.T, 0.0 * th, drag / plant.lever, p / plant.lever]
    return np.stack([t, th, v, a, plant.top * np.sin(th), *torques, sum(torques), *forces, sum(forces), -p * v],
                    axis=-1)


def reference_run(plant: Plant, f, fs, law, n, pitch0=0.0, rate0=0.0):
    """Rows (n + 1, N, fields) at t_0 .. t_n; ``law(motions)`` -> one ImpedanceCommand per flap for step k."""
    nf = plant.stiffness.size
    th, v, a, p, mem, mem_s = (np.zeros((n + 1, nf)) for _ in range(6))  # p: no PTO torque before a command
    th[0], v[0] = pitch0, rate0
    a[0] = solve(plant.mass, f[0] - plant.stiffness * th[0] - plant.drag * v[0] * np.abs(v[0]))
    w = v.copy()  # the rates with their trapezoid weights: mem[0] = 0 (no memory at t = 0)
    w[0] *= FIRST_WEIGHT
    r0, r0s = IMPLICIT_WEIGHT * DT * plant.kernel[0], IMPLICIT_WEIGHT * DT * plant.kernel_surge[0]
    for k in range(n):
        cmds = law([FlapMotion(k * DT, k, *x) for x in zip(th[k].tolist(), v[k].tolist(), a[k].tolist())])
        hp = memory(plant.kernel, w, k + 1)
        th[k + 1], v[k + 1], a[k + 1], p[k + 1] = step(plant, (th[k], v[k], a[k], p[k]), gains(cmds), f[k + 1], hp)
        w[k + 1] = v[k + 1]
        mem[k + 1] = r0 @ v[k + 1] + hp
        mem_s[k + 1] = r0s @ v[k + 1] + memory(plant.kernel_surge, w, k + 1)
    return output_rows(plant, th, v, a, p, f, fs, mem, mem_s)


def rel_error(actual, expected):
    """Per flap and column: max |actual - expected| / max |expected| (a column of zeros must be zeros)."""
    a, e = actual.reshape(actual.shape[0], -1), expected.reshape(expected.shape[0], -1)
    scale, diff = np.max(np.abs(e), axis=0), np.max(np.abs(a - e), axis=0)
    return np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), np.where(diff > 0, np.inf, 0.0))


def assert_matches(actual, expected, case=""):
    err = rel_error(actual, expected).reshape(-1, len(OUTPUT_FIELDS)).max(axis=0)
    print(f"{case}: max relative difference {err.max():.2e} ({OUTPUT_FIELDS[int(np.argmax(err))]})")
    assert err.max() <= TOL, {n: float(e) for n, e in zip(OUTPUT_FIELDS, err) if e > TOL}


# ------------------------------------------------------------------------ the cases
@functools.cache
def hydro_of(name):
    if name == "analytic":
        return analytic_hydro()
    device = load_device(CONFIG_DIR / "devices" / f"{name}.yaml")
    if shipped_paths(cache_key(device)[0]) is None:
        pytest.skip(f"{name}: no shipped hydro database for this device file (it would need a BEM run)")
    return get_hydro(device, cache_dir=_NO_USER_CACHE)


@functools.cache
def kernel_of(name):
    return radiation_kernel(hydro_of(name), DT)


def steps_of(kernel):
    """Steps of a case: 600 (60 s), at least 50 more than the kernel has samples (the memory drops its oldest lags)."""
    return max(600, kernel.pitch.shape[0] + 50)


WAVES = {"regular": dict(kind="regular", height=1.0, period=8.0, ramp_time=20.0),
         "irregular": dict(kind="irregular", spectrum="pm", hs=2.0, tp=8.0, seed=3, n_components=100, ramp_time=20.0)}


def wave_of(kind, depth):
    return wave_field(WaveSpec(**WAVES[kind]), water_depth=depth)


def scales(h):
    """(c0 = sqrt(M C_h) [N m s/rad] (damping ratio 1/2), C_h [N m/rad])."""
    return math.sqrt((h.inertia_hinge + h.added_mass_inf) * h.hydrostatic_stiffness), h.hydrostatic_stiffness


def command_case(name, c0, cst, fmax):
    """(command, drag [N m s^2/rad^2], pitch0 [rad], pitch_rate0 [rad/s]) of a fixed-command case."""
    return {"damper": (ImpedanceCommand(c0), 0.0, 0.0, 0.0),
            "spring_damper": (ImpedanceCommand(0.5 * c0, -0.3 * cst), 0.0, 0.0, 0.0),
            "saturated": (ImpedanceCommand(c0, torque_limit=0.1 * fmax), 0.0, 0.0, 0.0),
            "drag": (ImpedanceCommand(c0), 10.0 * c0, 0.0, 0.0),  # d theta'^2 = c0 theta' at 0.1 rad/s
            "initial_state": (ImpedanceCommand(c0), 0.0, 0.1, 0.05),
            "all": (ImpedanceCommand(0.5 * c0, -0.2 * cst, 0.03 * fmax, 0.15 * fmax), 5.0 * c0, -0.05, 0.03)}[name]


class Fixed:
    """A law with a fixed command (the batch run's compiled loop)."""
    name, gains = "fixed", {}

    def __init__(self, cmd):
        self.cmd = cmd

    def fixed_command(self, sea_state=None):
        return self.cmd

    def command(self, flap_state, sea_state=None):
        return self.cmd


class Scheduled(Fixed):
    """A command that changes every step with the state: every gain and the limit move."""

    def __init__(self, c0, cst, fmax):
        self.c0, self.cst, self.fmax = c0, cst, fmax

    def fixed_command(self, sea_state=None):
        return None

    def command(self, s, sea_state=None):
        return ImpedanceCommand(damping=self.c0 * (1 + 20 * abs(s.pitch)), stiffness=-0.2 * self.cst * math.cos(s.step),
                                torque_offset=0.05 * self.fmax * math.tanh(10 * s.pitch_rate),
                                torque_limit=self.fmax * (0.12 if s.step % 3 else 0.3))


@functools.cache
def flap_case(device, wave_kind, name):
    """(hydro, wave, simulator arguments, law, reference rows) of one single-flap case."""
    h = hydro_of(device)
    wave = wave_of(wave_kind, h.water_depth)
    n = steps_of(kernel_of(device))
    f, fs = excitation([h], wave, n + 1)
    (c0, cst), fmax = scales(h), np.max(np.abs(f))
    if name == "scheduled":
        law, drag, pitch0, rate0 = Scheduled(c0, cst, fmax), 0.0, 0.0, 0.0
    else:
        cmd, drag, pitch0, rate0 = command_case(name, c0, cst, fmax)
        law = Fixed(cmd)
    expected = reference_run(flap_plant(h, kernel_of(device), drag), f, fs, lambda s: [law.command(s[0])], n,
                             pitch0, rate0)[:, 0]
    pto = expected[:, COL["torque_pto"]]
    if name == "saturated":  # the cases do exercise what they are named for
        assert np.mean(np.abs(pto) == 0.1 * fmax) > 0.05
    if name == "drag":
        assert np.max(np.abs(expected[:, COL["torque_drag"]])) > 0.1 * np.max(np.abs(pto))
    args = dict(dt=DT, kernel=kernel_of(device), drag=drag, pitch0=pitch0, pitch_rate0=rate0)
    return h, wave, args, law, expected


def step_rows(sim, law, n):
    out = [sim.initial_row]
    for _ in range(n):
        o = sim.step(law.command(sim.state))
        out.append([getattr(o, name) for name in OUTPUT_FIELDS])
    return np.array(out)


@pytest.mark.parametrize("path", ["run", "run_deferred_surge", "step"])
@pytest.mark.parametrize("name", ["damper", "spring_damper", "saturated", "drag", "initial_state", "scheduled"])
@pytest.mark.parametrize("wave_kind", list(WAVES))
@pytest.mark.parametrize("device", DEVICES)
def test_flap_matches_reference(device, wave_kind, name, path):
    """Fixed commands (the batch run's compiled loop) and a state-dependent one (asked every step)."""
    h, wave, args, law, expected = flap_case(device, wave_kind, name)
    sim = FlapSimulator(h, wave, **args)
    if path == "step":
        actual = step_rows(sim, law, len(expected) - 1)
    else:
        rows = sim.run(law, len(expected) - 1, surge=path == "run")
        if sim.deferred_surge is not None:  # (None: a law asked every step has its rows complete)
            sim.deferred_surge.fill()  # (in place)
        actual = np.vstack([sim.initial_row, rows])
    assert_matches(actual, expected, f"{device} {wave_kind} {name} {path}")


def test_runs_and_steps_mixed_and_long():
    """A batch run, steps, a batch run without the surge, then steps through the history's moves to
    the front (when its free room runs out) and the step API's excitation chunks (2048 steps): one
    record, the reference's."""
    device, n = "wecsim_oswec", 2600
    h = hydro_of(device)
    wave = wave_of("irregular", h.water_depth)
    f, fs = excitation([h], wave, n + 1)
    (c0, cst), fmax = scales(h), np.max(np.abs(f))
    cmd, drag, pitch0, rate0 = command_case("all", c0, cst, fmax)
    assert n > kernel_of(device).pitch.shape[0] + 1000  # the whole kernel meets the ramped-up motion
    expected = reference_run(flap_plant(h, kernel_of(device), drag), f, fs, lambda s: [cmd], n, pitch0, rate0)[:, 0]
    sim = FlapSimulator(h, wave, DT, kernel=kernel_of(device), drag=drag, pitch0=pitch0, pitch_rate0=rate0)
    parts = [sim.initial_row[None], sim.run(Fixed(cmd), 301), step_rows(sim, Fixed(cmd), 203)[1:],
             sim.run(Fixed(cmd), 96, surge=False)]
    sim.deferred_surge.fill()
    parts.append(step_rows(sim, Fixed(cmd), n - 600)[1:])
    assert_matches(np.vstack(parts), expected, f"{device} mixed {n} steps")


# ---------------------------------------------------------------------------- arrays
def coupled_row(name, n=3, ratio=0.35, spacing=12.0):
    """(ArrayHydro, ArrayKernel): n copies of flap ``name`` along the wave, 12 m apart, coupled by
    ratio^|i-j| (positive definite for |ratio| < 1: a passive row), each with the deep-water phase lag
    of its position; the kernels are the flap's times the same couplings (K is linear in B)."""
    single, kernel = ArrayHydro.from_hinge(hydro_of(name)), kernel_of(name)
    i = np.arange(n)
    coupling = ratio ** np.abs(i[:, None] - i[None, :])
    x = spacing * i
    lag = np.exp(-1j * np.outer(single.omega ** 2 / single.g, x))[:, None, :]
    names = ("added_mass", "radiation_damping", "added_mass_inf", "added_mass_surge", "radiation_damping_surge",
             "added_mass_surge_inf")
    ah = dataclasses.replace(single, positions=np.column_stack([x, np.zeros(n)]),
                             **{k: getattr(single, k) * coupling for k in names},
                             excitation=single.excitation * lag, excitation_surge=single.excitation_surge * lag,
                             hydrostatic_stiffness=np.repeat(single.hydrostatic_stiffness, n),
                             inertia_hinge=np.repeat(single.inertia_hinge, n))
    return ah, ArrayKernel(DT, kernel.pitch[:, None, None] * coupling, kernel.surge[:, None, None] * coupling)


def array_laws(name, h, fmax, n):
    """(one law per flap, drag per flap, pitch0, pitch_rate0): different commands per flap."""
    c0, cst = scales(h)
    if name == "linear":
        laws = [Fixed(ImpedanceCommand(c0)), Fixed(ImpedanceCommand(0.5 * c0, -0.3 * cst)),
                Fixed(ImpedanceCommand(2.0 * c0, 0.2 * cst))]
        return laws[:n], np.zeros(n), 0.0, 0.0
    if name == "nonlinear":  # flap 1 saturates, flaps 2 and 3 have drag, 3 an offset and a limit
        laws = [Fixed(ImpedanceCommand(c0, torque_limit=0.1 * fmax)), Fixed(ImpedanceCommand(0.5 * c0, -0.2 * cst)),
                Fixed(ImpedanceCommand(c0, 0.0, 0.03 * fmax, 0.2 * fmax))]
        return laws[:n], np.array([0.0, 10.0 * c0, 5.0 * c0])[:n], np.array([0.05, -0.1, 0.0])[:n], \
            np.array([0.03, 0.05, -0.02])[:n]
    return [Scheduled(c0 * (1 + 0.5 * i), cst, fmax) for i in range(n)], np.zeros(n), 0.0, 0.0


def array_reference(ah, kernel, wave, name, n=None):
    """(laws, ArraySimulator arguments, reference rows (n + 1, N, fields)) of one array case."""
    n = steps_of(kernel) if n is None else n
    flaps = [ah.flap(i) for i in range(ah.n_flaps)]
    f, fs = excitation(flaps, wave, n + 1)
    laws, drag, pitch0, rate0 = array_laws(name, flaps[0], np.max(np.abs(f)), ah.n_flaps)
    expected = reference_run(array_plant(ah, kernel, drag), f, fs,
                             lambda s: [law.command(x) for law, x in zip(laws, s)], n, pitch0, rate0)
    if name == "nonlinear":  # the limit does act
        assert np.mean(np.abs(expected[:, 0, COL["torque_pto"]]) == 0.1 * np.max(np.abs(f))) > 0.05
    return laws, dict(kernel=kernel, drag=drag, pitch0=pitch0, pitch_rate0=rate0), expected


@functools.cache
def row_case(device, name, wave_kind):
    ah, kernel = coupled_row(device)
    wave = wave_of(wave_kind, ah.water_depth)
    return (ah, wave, *array_reference(ah, kernel, wave, name))


def array_steps(sim, laws, n):
    """The rows (n, N, fields) of n calls of ArraySimulator.step."""
    out = []
    for _ in range(n):
        res = sim.step([law.command(x) for law, x in zip(laws, sim.state)])
        out.append([[getattr(o, name) for name in OUTPUT_FIELDS] for o in res])
    return np.array(out)


def array_rows(ah, wave, laws, args, path, n):
    sim = ArraySimulator(ah, wave, DT, **args)
    return np.concatenate([sim.initial_rows[None], sim.run(laws, n) if path == "run" else array_steps(sim, laws, n)])


@pytest.mark.parametrize("path", ["run", "step"])
@pytest.mark.parametrize("name, wave_kind", [("linear", "regular"), ("nonlinear", "irregular"),
                                             ("scheduled", "irregular")])
@pytest.mark.parametrize("device", DEVICES)
def test_array_matches_reference(device, name, wave_kind, path):
    """Three coupled flaps, a different command per flap (fixed: the compiled loop; scheduled: asked every step)."""
    ah, wave, laws, args, expected = row_case(device, name, wave_kind)
    actual = array_rows(ah, wave, laws, args, path, len(expected) - 1)
    assert_matches(actual, expected, f"{device} row {name} {wave_kind} {path}")


def test_array_runs_and_steps_mixed_and_long():
    """Runs and steps of one record past the array's excitation chunk (2048 steps) and history ring."""
    n = 2300
    ah, kernel = coupled_row("wecsim_oswec")
    wave = wave_of("irregular", ah.water_depth)
    laws, args, expected = array_reference(ah, kernel, wave, "nonlinear", n)
    assert n > kernel.pitch.shape[0] + 1000
    sim = ArraySimulator(ah, wave, DT, **args)
    parts = [sim.initial_rows[None], sim.run(laws, 1001), array_steps(sim, laws, 99), sim.run(laws, n - 1100)]
    assert_matches(np.concatenate(parts), expected, f"wecsim_oswec row mixed {n} steps")


@pytest.mark.parametrize("path", ["run", "step"])
def test_one_flap_array_matches_reference(path):
    ah = ArrayHydro.from_hinge(hydro_of("wecsim_oswec"))
    wave = wave_of("irregular", ah.water_depth)
    laws, args, expected = array_reference(ah, array_radiation_kernel(ah, DT), wave, "nonlinear")
    actual = array_rows(ah, wave, laws, args, path, len(expected) - 1)
    assert_matches(actual, expected, f"1-flap array nonlinear {path}")


@pytest.mark.parametrize("path", ARRAY_FILES, ids=lambda p: p.stem)
def test_shipped_array_file_matches_reference(path):
    array = load_array(path)
    if not array_cache_paths(array)[1].is_file():
        pytest.skip(f"{path.name}: its database is neither shipped nor cached (a {array.n_flaps}-flap BEM, "
                    "minutes: `oswec array hydro` first); the coupled rows above cover the N-flap step")
    ah = get_array_hydro(array)
    wave = wave_of("irregular", ah.water_depth)
    laws, args, expected = array_reference(ah, array_radiation_kernel(ah, DT), wave, "nonlinear")
    assert_matches(array_rows(ah, wave, laws, args, "run", len(expected) - 1), expected, path.stem)
