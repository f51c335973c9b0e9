"""The N-flap time domain's numbers across the speed-ups of its compiled core (issue 18's benchmark).

A synthetic coupled row built from the shipped WEC-Sim flap (no BEM): couplings
``X_ij = X(w) r^|i-j|`` for the added mass, damping and their surge twins (positive definite
for |r| < 1, so the row is passive) and a phase lag per flap along the wave. Checked: the radiation
torque of every recorded step against a plain-numpy trapezoid convolution of the recorded pitch
rates (1e-10 of its largest value), and pitch / absorbed power pinned to 1e-10 relative (values of
issue 24's one hydro interpolant; the speed-up before it kept the pinned numbers of the direct memory
sum and per-step eliminations to 1e-10).
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import pytest

from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS
from oswec_ros.dynamics.array_simulator import ArraySimulator
from oswec_ros.hydro import ArrayHydro, get_hydro
from oswec_ros.pto import ImpedanceCommand
from oswec_ros.waves import irregular_wave

COL = {name: i for i, name in enumerate(OUTPUT_FIELDS)}
N_STEPS = 1500
PINNED_STEPS = (200, 700, 1499)
_NO_USER_CACHE = Path(tempfile.mkdtemp(prefix="oswec-no-cache-"))
# pitch [rad] at PINNED_STEPS and mean absorbed power [W] per flap on the shipped database, from the
# code after the speed-up and the one hydro interpolant (issue 24: the flaps' excitation, rotating in
# phase by up to 0.66 rad between BEM frequencies, through a cubic spline, not linearly: a linear
# interpolation shrank it between the grid points; the flaps' powers rose 0.5-16 %)
PINNED = {
    3: {"pitch": [[-0.06579026965207864, -0.05365793661532935, 0.06591517533935846], [-0.1940567121582206, 0.14630133206724627, 0.19747700828108936], [0.005836070978892695, 0.23615379402700767, 0.11509980088121693]],
        "power": [55867.11618420279, 84964.36182513829, 113501.64410931882]},
    5: {"pitch": [[-0.06668982995378187, -0.055570255259753544, 0.04077854068502008, 0.10387732423644565, -0.06032278575023364], [-0.19449287111048175, 0.14692554050254505, 0.18626902325914604, 0.06842655106766111, -0.13915166591265202], [0.006788024554576281, 0.23554188562440567, 0.09885719757556936, 0.009784165796592562, 0.03397227504902657]],
        "power": [55833.061187877815, 86645.56829306734, 95255.6138519116, 108717.1134002767, 159320.67334950736]},
}


def coupled_row(n: int, ratio: float = 0.35, spacing: float = 12.0) -> ArrayHydro:
    """n copies of the shipped WEC-Sim flap along the wave direction, coupled by ratio^|i-j|."""
    # the shipped database, never a user's own BEM of it (a re-run differs by ~1e-5: threaded round-off)
    single = ArrayHydro.from_hinge(get_hydro(load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml"),
                                             cache_dir=_NO_USER_CACHE))
    i = np.arange(n)
    coupling = ratio ** np.abs(i[:, None] - i[None, :])
    x = spacing * i
    lag = np.exp(-1j * np.outer(single.omega ** 2 / single.g, x))[:, None, :]  # deep-water phase per flap

    def matrix(one):
        return one * coupling

    return dataclasses.replace(
        single, positions=np.column_stack([x, np.zeros(n)]),
        added_mass=matrix(single.added_mass), radiation_damping=matrix(single.radiation_damping),
        added_mass_inf=matrix(single.added_mass_inf), added_mass_surge=matrix(single.added_mass_surge),
        radiation_damping_surge=matrix(single.radiation_damping_surge),
        added_mass_surge_inf=matrix(single.added_mass_surge_inf),
        excitation=single.excitation * lag, excitation_surge=single.excitation_surge * lag,
        hydrostatic_stiffness=np.repeat(single.hydrostatic_stiffness, n), inertia_hinge=np.repeat(single.inertia_hinge, n))


def laws(n: int):
    """Different dampers, one of them torque-limited (the coupled sweeps)."""
    out = [ImpedanceCommand(damping=6e6 + 3e6 * k) for k in range(n)]
    out[1] = ImpedanceCommand(damping=2.5e7, torque_limit=1.5e6)
    return out


@pytest.fixture(scope="module", params=[3, 5], ids=["3 flaps", "5 flaps"])
def run(request):
    n = request.param
    h = coupled_row(n)
    wave = irregular_wave(2.5, 8.0, seed=3, water_depth=h.water_depth, ramp_time=40.0)
    sim = ArraySimulator(h, wave, 0.1, pitch_rate0=0.01)
    rows = np.concatenate([sim.initial_rows[None], sim.run(laws(n), N_STEPS)])
    return n, sim, rows


def plain_radiation_torque(kernel, v) -> np.ndarray:
    """-int_0^t K(t - tau) theta'(tau) dtau by the trapezoid rule on the step grid (rows: time, flap)."""
    dt, k = kernel.dt, kernel.pitch
    weights = v.copy()
    weights[0] *= 0.5  # the first sample's end weight
    n_steps, n = v.shape
    out = np.zeros((n_steps, n))
    for i in range(n):
        for j in range(n):
            out[:, i] -= dt * np.convolve(weights[:, j], k[:, i, j])[:n_steps]
            out[:, i] += dt * 0.5 * k[0, i, j] * weights[:, j]  # lag 0 takes half weight: the end sample
    out[0] = 0.0  # t = 0: no memory yet
    return out


def test_radiation_torque_is_the_trapezoid_convolution(run):
    n, sim, rows = run
    v = rows[:, :, COL["pitch_rate"]]
    plain = plain_radiation_torque(sim.kernel, v)
    actual = rows[:, :, COL["torque_radiation"]]
    scale = np.max(np.abs(plain))
    assert scale > 1e4
    np.testing.assert_array_less(np.max(np.abs(actual - plain), axis=0), 1e-10 * scale)


def test_pinned_pitch_and_power(run):
    n, _, rows = run
    pitch = rows[1:][list(PINNED_STEPS), :, COL["pitch"]]
    power = np.mean(rows[1:, :, COL["power"]], axis=0)
    np.testing.assert_allclose(pitch, PINNED[n]["pitch"], rtol=1e-10, atol=1e-10 * np.max(np.abs(rows[:, :, 1])))
    np.testing.assert_allclose(power, PINNED[n]["power"], rtol=1e-10)
    assert np.max(np.abs(rows[:, 1, COL["torque_pto"]])) == pytest.approx(1.5e6)  # the limit acts


def test_step_api_is_the_batch_run(run):
    """The step API (with a non-fixed command every step) gives the batch run's numbers exactly."""
    n, sim, rows = run
    h = sim.hydro
    wave = sim.wave
    stepper = ArraySimulator(h, wave, 0.1, pitch_rate0=0.01)
    cmds = laws(n)
    stepped = np.array([[[o.t, *dataclasses.astuple(o)[2:]] for o in stepper.step(cmds)] for _ in range(300)])
    np.testing.assert_array_equal(stepped, rows[1:301])


def test_step_api_with_drag_and_changing_commands(run):
    """Drag and a command changing every step (sweeps every step): the memory as the plain convolution."""
    n, sim, _ = run
    stepper = ArraySimulator(sim.hydro, sim.wave, 0.1, drag=2e6, pitch0=0.02)
    rows = [stepper.initial_rows.copy()]
    for k in range(400):
        cmd = ImpedanceCommand(damping=1e7, stiffness=-1e6 * (k % 3), torque_limit=1.5e6)
        stepper.step([cmd] * n)
        rows.append(np.array([[o.t, *dataclasses.astuple(o)[2:]] for o in stepper.output]))
    rows = np.array(rows)
    plain = plain_radiation_torque(stepper.kernel, rows[:, :, COL["pitch_rate"]])
    np.testing.assert_array_less(np.max(np.abs(rows[:, :, COL["torque_radiation"]] - plain), axis=0),
                                 1e-10 * np.max(np.abs(plain)))


@pytest.mark.parametrize("length", [2, 3, 50, 64, 65, 129])
def test_short_kernels_against_the_plain_convolution(length):
    """Kernels shorter than, equal to and just past the memory's block (a block of its own length, one
    or two segments): still the plain trapezoid convolution."""
    h = coupled_row(3)
    wave = irregular_wave(2.0, 8.0, seed=4, water_depth=h.water_depth, ramp_time=20.0)
    full = ArraySimulator(h, None, 0.1).kernel
    kernel = dataclasses.replace(full, pitch=full.pitch[:length], surge=full.surge[:length])
    sim = ArraySimulator(h, wave, 0.1, kernel=kernel, pitch_rate0=0.01)
    rows = np.concatenate([sim.initial_rows[None], sim.run(laws(3), 700)])
    plain = plain_radiation_torque(kernel, rows[:, :, COL["pitch_rate"]])
    np.testing.assert_array_less(np.max(np.abs(rows[:, :, COL["torque_radiation"]] - plain), axis=0),
                                 1e-10 * np.max(np.abs(plain)))
