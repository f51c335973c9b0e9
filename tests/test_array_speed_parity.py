"""The N-flap time domain's numbers across the speed-ups of its compiled core (issue 18's benchmark).

A synthetic coupled row built from the shipped WEC-Sim flap (no BEM): couplings
``X_ij = X(w) r^|i-j|`` for the added mass, damping and their surge twins (positive definite
for |r| < 1, so the row is passive) and a phase lag per flap along the wave. Checked: the radiation
torque of every recorded step against a plain-numpy trapezoid convolution of the recorded pitch
rates (1e-10 of its largest value), and pitch / absorbed power pinned from the code before the
speed-up (the direct memory sum and per-step eliminations) to 1e-10 relative.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from oswec_ros.array.coefficients import ArrayHydro
from oswec_ros.array.simulator import ArraySimulator
from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.dynamics import OUTPUT_FIELDS
from oswec_ros.hydro import get_hydro
from oswec_ros.pto import ImpedanceCommand, LinearDamper, TorqueLimit
from oswec_ros.waves import irregular_wave

COL = {name: i for i, name in enumerate(OUTPUT_FIELDS)}
N_STEPS = 1500
PINNED_STEPS = (200, 700, 1499)
# pitch [rad] at PINNED_STEPS and mean absorbed power [W] per flap, from the code before the speed-up
PINNED = {
    3: {"pitch": [[-0.06545927460530919, -0.05248672017316338, 0.06288173231831604],
                  [-0.19236734883781278, 0.1475868189914436, 0.1933983720141166],
                  [0.006999960758694371, 0.23490682145239777, 0.11158353911437147]],
        "power": [55576.699844009745, 83957.12255386567, 108284.43073554391]},
    5: {"pitch": [[-0.06637706846138546, -0.054288456958076846, 0.03956379078981779, 0.0961618167288571,
                   -0.05364665035809791],
                  [-0.19275093762037013, 0.1481461008930533, 0.18432748466194407, 0.06111948562519241,
                   -0.1351300998057279],
                  [0.007959762487124683, 0.23416001929222144, 0.09500403818609837, 0.011997250614696645,
                   0.03434672636228495]],
        "power": [55544.86443770831, 85582.05100340315, 90514.95457694662, 98391.61562518515, 137609.99936677373]},
}


def coupled_row(n: int, ratio: float = 0.35, spacing: float = 12.0) -> ArrayHydro:
    """n copies of the shipped WEC-Sim flap along the wave direction, coupled by ratio^|i-j|."""
    single = ArrayHydro.from_hinge(get_hydro(load_device(CONFIG_DIR / "devices" / "wecsim_oswec.yaml")))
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
    out = [LinearDamper(6e6 + 3e6 * k) for k in range(n)]
    out[1] = TorqueLimit(LinearDamper(2.5e7), 1.5e6)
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
    cmds = [law.fixed_command(wave) for law in laws(n)]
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
