"""Validation of the Cummins solver against closed forms of an exactly Kramers-Kronig-consistent
radiation model (analytic_hydro): K^(s) = alpha s / (s^2 + 2 beta s + w0^2)."""

import math

import numpy as np
import pytest

from oswec_ros.dynamics import OUTPUT_FIELDS, FlapSimulator, excitation_from_elevation, radiation_kernel
from oswec_ros.frequency import frequency_response
from oswec_ros.hydro.analytic import analytic_hydro, analytic_kernel
from oswec_ros.dynamics.plant import Plant
from oswec_ros.pto import ImpedanceCommand, Limits
from oswec_ros.waves import regular_wave, wave_from_elevation, wave_from_spectrum, pierson_moskowitz

PARAMS = dict(inertia=5.0e6, added_mass_inf=17.0e6, stiffness=6.44e6, radiation_gain=40.0e6,
              radiation_frequency=1.0, radiation_decay=0.8)
HYDRO = analytic_hydro(**PARAMS)
COL = {n: i for i, n in enumerate(OUTPUT_FIELDS)}


def exact_impedance(s, p=PARAMS, damping=0.0, stiffness=0.0):
    """Laplace-domain impedance of the flap + linear PTO, torque per unit pitch rate (closed form)."""
    radiation = p["radiation_gain"] * s / (s**2 + 2 * p["radiation_decay"] * s + p["radiation_frequency"] ** 2)
    return s * (p["inertia"] + p["added_mass_inf"]) + radiation + damping + (p["stiffness"] + stiffness) / s


def exact_pitch_rao(omega, damping=0.0, stiffness=0.0):
    """Pitch per unit amplitude from the closed-form impedance and the database's excitation."""
    s = 1j * np.asarray(omega, float)
    return HYDRO.excitation_at(omega) / (s * exact_impedance(s, damping=damping, stiffness=stiffness))


def steady_amplitude(t, x, omega, t_start):
    """Least-squares amplitude of the omega harmonic of x(t) for t >= t_start."""
    sel = t >= t_start
    basis = np.c_[np.cos(omega * t[sel]), np.sin(omega * t[sel]), np.ones(sel.sum())]
    coef = np.linalg.lstsq(basis, x[sel], rcond=None)[0]
    return math.hypot(coef[0], coef[1])


def run(wave, model, n_steps, dt=0.1, **kwargs):
    sim = FlapSimulator(HYDRO, wave, dt, **kwargs)
    return np.vstack([sim.initial_row, sim.run(model, n_steps)])


def test_state_space_fit_recovers_the_second_order_model():
    """The fit sees the kernel without the B tail beyond 30 rad/s, so the poles are ~2 % off."""
    fit = FlapSimulator(HYDRO, None, 0.1, radiation="state_space").radiation.fits[0]
    assert fit.order == 2 and fit.stable
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(fit.A)),
                               np.sort_complex(np.array(HYDRO.meta["radiation_poles"])), rtol=0.03)


@pytest.mark.parametrize("period", [4.0, 8.0, 12.0])
def test_state_space_radiation_matches_the_convolution(period):
    omega, wave = 2 * math.pi / period, regular_wave(2.5, period, ramp_time=60.0, water_depth=10.9)
    conv = run(wave, ImpedanceCommand(damping=1e7), 3000)
    ss = run(wave, ImpedanceCommand(damping=1e7), 3000, radiation="state_space")
    amplitudes = [steady_amplitude(r[:, 0], r[:, COL["pitch"]], omega, 150.0) for r in (conv, ss)]
    assert amplitudes[1] == pytest.approx(amplitudes[0], rel=0.015)


def test_kernel_matches_closed_form():
    """K(t) from B(w) vs the closed form. Near t = 0 the kernel misses the B tail beyond the
    database's 30 rad/s ((2/pi) int_30^inf B dw = 3.4 % of K(0)), a spike too fast to matter:
    in the band the sampled kernel must reproduce B(w) within 0.1 %."""
    kernel = radiation_kernel(HYDRO, 0.1)
    t = 0.1 * np.arange(kernel.pitch.size)
    exact = analytic_kernel(HYDRO, t)
    late = t >= 1.0
    assert np.max(np.abs(kernel.pitch - exact)[late]) < 3e-3 * exact[0]
    assert np.max(np.abs(kernel.surge * 5.0 - exact)[late]) < 3e-3 * exact[0]  # surge = pitch / lever
    # the radiation damping the sampled kernel applies (trapezoid weights) vs B(w)
    w = HYDRO.omega[HYDRO.omega < 25.0]
    weights = np.full(t.size, 0.1)
    weights[0] = 0.05
    b_sampled = np.cos(np.outer(w, t)) @ (weights * kernel.pitch)
    assert np.max(np.abs(b_sampled - HYDRO.radiation_damping[: w.size])) < 1e-3 * np.max(HYDRO.radiation_damping)


@pytest.mark.parametrize("period", [4.0, 8.0, 12.0])
def test_regular_wave_amplitude_and_power_match_frequency_domain(period):
    """Steady amplitude and mean power within 1 % of the frequency-domain response."""
    omega, amp, c = 2 * math.pi / period, 1.25, 1.0e7
    rows = run(regular_wave(2 * amp, period, ramp_time=60.0, water_depth=10.9), ImpedanceCommand(damping=c), 4000)
    t = rows[:, 0]
    rao = abs(exact_pitch_rao(omega, damping=c)) * amp
    assert steady_amplitude(t, rows[:, COL["pitch"]], omega, 200.0) == pytest.approx(rao, rel=0.01)
    n_periods = int((400.0 - 200.0) / period)
    sel = t >= 400.0 - n_periods * period - 1e-9
    mean_power = np.trapezoid(rows[sel, COL["power"]], t[sel]) / (t[sel][-1] - t[sel][0])
    assert mean_power == pytest.approx(0.5 * c * omega**2 * rao**2, rel=0.01)


def test_frequency_response_matches_closed_form():
    omega = np.linspace(0.2, 3.0, 15)
    np.testing.assert_allclose(frequency_response(HYDRO, omega, damping=3e6, stiffness=1e6),
                               exact_pitch_rao(omega, damping=3e6, stiffness=1e6), rtol=2e-3)


@pytest.mark.parametrize("radiation", ["convolution", "state_space"])
def test_step_and_batch_agree(radiation):
    wave = regular_wave(2.0, 7.0, ramp_time=20.0, water_depth=10.9)
    sim = FlapSimulator(HYDRO, wave, 0.1, radiation=radiation)
    outputs = [sim.step(ImpedanceCommand(damping=2e6)) for _ in range(2500)]  # crosses a chunk boundary
    stepped = np.array([[getattr(out, f) for f in OUTPUT_FIELDS] for out in outputs])
    batch = FlapSimulator(HYDRO, wave, 0.1, radiation=radiation).run(ImpedanceCommand(damping=2e6), 2500)
    scale = np.max(np.abs(batch), axis=0) + 1e-300
    assert np.max(np.abs(stepped - batch) / scale) < 1e-12


def test_stateful_law_batch_equals_step_api():
    """The plant's end stop makes the damper state-dependent: the batch run asks every step, as the step API."""
    wave = regular_wave(3.0, 9.0, ramp_time=20.0, water_depth=10.9)
    law, limits = ImpedanceCommand(damping=1e6), Limits(stroke_limit=0.15)
    batch = Plant(HYDRO, wave, 0.1, limits=limits).run([law], 1500)[:, 0]
    plant = Plant(HYDRO, wave, 0.1, limits=limits)
    for k in range(1500):
        out, = plant.step([law])
    assert out.pitch == batch[-1, COL["pitch"]] and out.power == batch[-1, COL["power"]]
    assert np.max(np.abs(batch[:, COL["pitch"]])) > 0.15  # the stop acted


def test_torque_total_is_inertia_times_acceleration():
    rows = run(regular_wave(2.0, 6.0, ramp_time=20.0, water_depth=10.9), ImpedanceCommand(damping=5e6), 600, drag=1e6)
    np.testing.assert_allclose(rows[:, COL["torque_total"]], PARAMS["inertia"] * rows[:, COL["pitch_acc"]],
                               rtol=1e-9, atol=1e-6 * np.max(np.abs(rows[:, COL["torque_total"]])))


def test_free_decay_period_and_damping_match_the_characteristic_roots():
    """Free decay: zero-crossing period vs the dominant root of the exact characteristic
    polynomial s^2 (I + A_inf) + s K^(s) + C = 0, and close to the undamped natural period."""
    p = PARAMS
    b, w0 = p["radiation_decay"], p["radiation_frequency"]
    m = p["inertia"] + p["added_mass_inf"]
    # (m s^2 + C)(s^2 + 2 b s + w0^2) + alpha s^2 = 0
    poly = np.polyadd(np.polymul([m, 0.0, p["stiffness"]], [1.0, 2 * b, w0**2]), [p["radiation_gain"], 0.0, 0.0])
    roots = np.roots(poly)
    flap = max((r for r in roots if r.imag > 0), key=lambda r: r.real)  # the slowest oscillatory mode
    rows = run(None, PtoCommandLaw(ImpedanceCommand()), 3000, dt=0.05, pitch0=0.1)
    t, theta = rows[:, 0], rows[:, COL["pitch"]]
    # zero crossings by linear interpolation, after the fast radiation mode has died out
    i = np.flatnonzero((theta[:-1] > 0) != (theta[1:] > 0))
    crossings = t[i] - theta[i] * (t[i + 1] - t[i]) / (theta[i + 1] - theta[i])
    crossings = crossings[crossings > 10.0]
    period = 2 * np.mean(np.diff(crossings[:5]))
    assert period == pytest.approx(2 * math.pi / flap.imag, rel=0.01)
    # log decrement over one period of the extrema after the first crossing
    peaks = [np.max(np.abs(theta[(t > a) & (t < c)])) for a, c in zip(crossings[:3], crossings[1:4])]
    assert peaks[2] / peaks[0] == pytest.approx(math.exp(flap.real * period), rel=0.03)
    # the undamped natural period w^2 (I + A(w)) = C is 18.3 s: damping (zeta = 0.17) and the
    # frequency dependence of A(w) lengthen the free period to 19.9 s
    assert HYDRO.natural_period < period < 1.1 * HYDRO.natural_period


class PtoCommandLaw:
    """A law that always sends the same command (for tests)."""

    name = "fixed"
    gains = {}

    def __init__(self, cmd):
        self.cmd = cmd

    def fixed_command(self, sea_state=None):
        return self.cmd

    def command(self, flap_state, sea_state=None):
        return self.cmd


def work(rows, torque, t):
    return np.trapezoid(rows[:, COL[torque]] * rows[:, COL["pitch_rate"]], t)


@pytest.mark.parametrize("drag", [0.0, 3e6])
def test_energy_balance(drag):
    """Excitation work = PTO energy + radiated energy + drag losses + change of stored energy, within 1 %."""
    wave = wave_from_spectrum(lambda w: pierson_moskowitz(w, 2.5, 8.0), 0.3, 3.0, seed=3, n_components=120,
                              ramp_time=50.0, water_depth=10.9)
    rows = run(wave, ImpedanceCommand(damping=8e6), 3000, drag=drag)
    t = rows[:, 0]
    excitation = work(rows, "torque_excitation", t)
    radiated = -work(rows, "torque_radiation", t)
    dissipated = -work(rows, "torque_drag", t)
    absorbed = np.trapezoid(rows[:, COL["power"]], t)
    v, th = rows[:, COL["pitch_rate"]], rows[:, COL["pitch"]]
    stored = lambda k: 0.5 * (PARAMS["inertia"] + PARAMS["added_mass_inf"]) * v[k] ** 2 + 0.5 * PARAMS["stiffness"] * th[k] ** 2  # noqa: E731
    assert radiated > 0 and absorbed > 0
    assert excitation == pytest.approx(absorbed + radiated + dissipated + stored(-1) - stored(0), rel=0.01)


def test_irregular_pitch_variance_matches_spectral_estimate():
    """Components on a grid dw = 2 pi / 200 s repeat every 200 s: over one repeat period the
    time-domain variance must equal sum a_j^2 |RAO_j|^2 / 2."""
    dw = 2 * math.pi / 200.0
    wave = wave_from_spectrum(lambda w: pierson_moskowitz(w, 2.0, 8.0), 0.3, 0.3 + 90 * dw, seed=7,
                              n_components=90, ramp_time=60.0, water_depth=10.9)
    c = 6e6
    rows = run(wave, ImpedanceCommand(damping=c), 4000)
    sel = rows[:, 0] > 200.0
    spectral = np.sum(0.5 * wave.amplitude**2 * np.abs(exact_pitch_rao(wave.omega, damping=c)) ** 2)
    assert np.var(rows[sel, COL["pitch"]]) == pytest.approx(spectral, rel=0.02)


def test_linearity_twice_the_height_twice_the_response():
    small = run(regular_wave(1.0, 7.0, ramp_time=30.0, water_depth=10.9), ImpedanceCommand(damping=4e6), 1500)
    large = run(regular_wave(2.0, 7.0, ramp_time=30.0, water_depth=10.9), ImpedanceCommand(damping=4e6), 1500)
    for name in ("pitch", "pitch_rate", "torque_radiation", "force_surge_total"):
        np.testing.assert_allclose(large[:, COL[name]], 2 * small[:, COL[name]], rtol=1e-9,
                                   atol=1e-12 * np.max(np.abs(large[:, COL[name]])))
    np.testing.assert_allclose(large[:, COL["power"]], 4 * small[:, COL["power"]], rtol=1e-9, atol=1e-9)


def test_time_step_independence():
    """dt = 0.05 s and 0.1 s give the same steady response within 0.5 %."""
    omega = 2 * math.pi / 6.0
    wave = regular_wave(2.0, 6.0, ramp_time=60.0, water_depth=10.9)
    coarse = run(wave, ImpedanceCommand(damping=5e6, stiffness=-1e6), 3000, dt=0.1)
    fine = run(wave, ImpedanceCommand(damping=5e6, stiffness=-1e6), 6000, dt=0.05)
    a_coarse = steady_amplitude(coarse[:, 0], coarse[:, COL["pitch"]], omega, 150.0)
    a_fine = steady_amplitude(fine[:, 0], fine[:, COL["pitch"]], omega, 150.0)
    assert a_coarse == pytest.approx(a_fine, rel=0.005)
    assert a_fine == pytest.approx(abs(exact_pitch_rao(omega, 5e6, -1e6)), rel=0.005)


def test_quadratic_drag_matches_harmonic_balance():
    """Regular wave with drag d v|v|: amplitude vs the equivalent linear damping 8 d w |Theta| / (3 pi)."""
    omega, amp, d = 2 * math.pi / 8.0, 1.5, 2e7
    rows = run(regular_wave(2 * amp, 8.0, ramp_time=60.0, water_depth=10.9), ImpedanceCommand(damping=1e6), 4000, drag=d)
    theta = abs(exact_pitch_rao(omega, damping=1e6)) * amp
    for _ in range(50):  # fixed point of the Lorentz linearisation
        theta = abs(exact_pitch_rao(omega, damping=1e6 + 8 * d * omega * theta / (3 * math.pi))) * amp
    assert steady_amplitude(rows[:, 0], rows[:, COL["pitch"]], omega, 200.0) == pytest.approx(theta, rel=0.02)
    assert theta < 0.9 * abs(exact_pitch_rao(omega, damping=1e6)) * amp  # the drag matters here


def test_torque_limit_saturates_inside_the_step():
    wave = regular_wave(2.5, 8.0, ramp_time=30.0, water_depth=10.9)
    free = run(wave, ImpedanceCommand(damping=2e7), 2000)
    peak = np.max(np.abs(free[:, COL["torque_pto"]]))
    limited = run(wave, ImpedanceCommand(damping=2e7, torque_limit=0.5 * peak), 2000)
    assert np.max(np.abs(limited[:, COL["torque_pto"]])) == pytest.approx(0.5 * peak, rel=1e-12)
    assert np.trapezoid(limited[:, COL["power"]]) < np.trapezoid(free[:, COL["power"]])
    loose = run(wave, ImpedanceCommand(damping=2e7, torque_limit=2 * peak), 2000)
    np.testing.assert_array_equal(loose, free)


def test_stroke_limit_bounds_the_pitch():
    wave = regular_wave(3.0, 10.0, ramp_time=30.0, water_depth=10.9)
    free = run(wave, ImpedanceCommand(damping=1e6), 2000)
    stroke = 0.5 * np.max(np.abs(free[:, COL["pitch"]]))
    # the plant's end stop: natural period 1 s against I_h + A_inf, critically damped
    limited = Plant(HYDRO, wave, 0.1, limits=Limits(stroke_limit=stroke)).run([ImpedanceCommand(damping=1e6)], 2000)
    assert np.max(np.abs(limited[:, 0, COL["pitch"]])) < 1.2 * stroke


def test_excitation_from_elevation_matches_components():
    """The excitation impulse response applied to an elevation record equals the component sum."""
    dt, n = 0.1, 4000
    wave = wave_from_spectrum(lambda w: pierson_moskowitz(w, 2.0, 7.0), 0.4, 3.0, seed=11, n_components=80,
                              ramp_time=0.0, water_depth=10.9)
    t = dt * np.arange(n)
    series = excitation_from_elevation(HYDRO, wave.elevation(t), dt)
    direct = np.real(np.exp(1j * np.outer(t, wave.omega)) @ (wave.amplitude * np.exp(1j * wave.phase)
                                                               * HYDRO.excitation_at(wave.omega)))
    mid = slice(500, n - 500)  # away from the record's ends (IRF half-length 40 s)
    rms = np.sqrt(np.mean(direct[mid] ** 2))
    assert np.sqrt(np.mean((series.pitch[mid] - direct[mid]) ** 2)) < 0.01 * rms
    # and a simulation driven by it matches one driven by the wave's DFT components
    measured = wave_from_elevation(t, wave.elevation(t), water_depth=10.9)
    by_irf = run(series, ImpedanceCommand(damping=5e6), 3000)
    by_components = run(measured, ImpedanceCommand(damping=5e6), 3000)
    sel = slice(1000, 3000)
    scale = np.max(np.abs(by_components[sel, COL["pitch"]]))
    assert np.max(np.abs(by_irf[sel, COL["pitch"]] - by_components[sel, COL["pitch"]])) < 0.02 * scale
