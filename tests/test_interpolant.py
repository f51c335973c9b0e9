"""One hydro interpolant (issue 24): the radiation kernel, the frequency domain, the limits and the
controllers' tuning read the same coefficients at any frequency, so a bound bounds its plant.

The property, on every shipped device: reactive (complex-conjugate) control in regular waves at
5, 8 and 12 s absorbs between 99.0 % and 100.2 % of |F|^2 / (8 B) computed by the same code
(before: 101.3 % at 8 s and 101.6 % at 12 s on the WEC-Sim flap, the bound's B interpolated
linearly, the kernel's with a spline, and the kernel cut at 60 s while still significant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from oswec_ros.chain import simulate
from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.control import ControllerPto, load_controller, plant_description
from oswec_ros.control.limits import unconstrained_limit
from oswec_ros.control.reactive import conjugate_gains
from oswec_ros.dynamics import radiation_kernel
from oswec_ros.frequency import intrinsic_impedance
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.analytic import analytic_hydro
from oswec_ros.hydro.interpolate import Curve
from oswec_ros.hydro.irf import fine_damping, ogilvie_damping
from oswec_ros.waves import regular_wave

DEVICES = sorted(p.stem for p in (CONFIG_DIR / "devices").glob("*.yaml"))
PERIODS = (5.0, 8.0, 12.0)
DT = 0.1


@pytest.fixture(scope="module", params=DEVICES)
def hydro(request):
    return get_hydro(load_device(CONFIG_DIR / "devices" / f"{request.param}.yaml"))


@pytest.mark.parametrize("period", PERIODS)
def test_reactive_control_absorbs_the_limit_of_the_same_code(hydro, period):
    wave = regular_wave(0.5, period, water_depth=hydro.water_depth, ramp_time=100.0)
    pto = ControllerPto(load_controller("reactive"), plant_description(hydro, DT, sea_state=wave))
    result = simulate(hydro, wave, pto, 400.0, DT, water_depth=hydro.water_depth, window_start=400.0 - 10 * period)
    ratio = result.summary.power.mean_power / unconstrained_limit(hydro, wave)
    print(f"{hydro.meta.get('device', '')} T {period} s: reactive / limit = {ratio:.5f}")  # measured 0.9996-1.0012
    assert 0.990 <= ratio <= 1.002


def test_every_reader_of_b_gets_the_kernels_curve(hydro):
    """The frequency domain, the limit and the reactive gains take B from the curve the radiation
    kernel is built on (fine_damping), at frequencies between the BEM's."""
    w = 0.5 * (hydro.omega[3:-1:7] + hydro.omega[4::7])  # midway between BEM frequencies
    w_fine, b_fine = fine_damping(hydro.omega, hydro.radiation_damping, n_fine=200001)
    on_kernel_grid = np.interp(w, w_fine, b_fine)  # the fine grid resolves the curve to ~1e-7
    np.testing.assert_allclose(hydro.damping_at(w), on_kernel_grid, rtol=1e-6)
    np.testing.assert_allclose(intrinsic_impedance(hydro, w).real, hydro.damping_at(w), rtol=1e-15)
    assert conjugate_gains(hydro, float(w[1]))[0] == pytest.approx(float(hydro.damping_at(w[1])), rel=1e-15)
    wave = regular_wave(1.0, 2 * math.pi / float(w[1]), water_depth=hydro.water_depth)
    f = abs(hydro.excitation_at(w[1:2])[0]) * 0.5
    assert unconstrained_limit(hydro, wave) == pytest.approx(f**2 / (8 * float(hydro.damping_at(w[1]))), rel=1e-12)


def test_the_kernel_gives_back_the_curves_damping_in_the_wave_band(hydro):
    """The kernel (cut where it has decayed, not at WEC-Sim's 60 s) transforms back to B within
    0.15 % from 4 to 12 s: what the plant absorbs against is what the bound uses."""
    kernel = radiation_kernel(hydro, DT)
    t = DT * np.arange(kernel.pitch.size)
    w = 2 * np.pi / np.array([4.0, 5.0, 8.0, 12.0])
    error = ogilvie_damping(t, kernel.pitch, w) / hydro.damping_at(w) - 1
    assert np.max(np.abs(error)) < 1.5e-3, error


def test_the_curve_is_a_spline_through_the_data_anchored_at_zero_with_the_tail_above():
    h = analytic_hydro(omega=np.linspace(0.2, 3.0, 15))
    curve = Curve(h.omega, h.radiation_damping, "damping")
    np.testing.assert_allclose(curve(h.omega), h.radiation_damping, rtol=1e-14)  # through the BEM values
    assert curve(np.array([0.0]))[0] == 0.0                                       # B(0) = 0
    assert np.all(curve(np.linspace(0.0, 6.0, 500)) >= 0)                        # never negative
    above = curve(np.array([4.0, 6.0]))
    assert 0 < above[1] < above[0] < h.radiation_damping[-1]                      # the decaying tail
    x = Curve(h.omega, h.excitation, "excitation")(np.array([0.1, 3.5]))
    assert np.all(x == 0)                                                         # nothing known outside


def test_curves_are_evaluated_once_per_frequency_set():
    """A sweep's runs share their sea's frequencies: the second evaluation is the first's array."""
    h = analytic_hydro()
    w = np.linspace(0.3, 2.0, 500)
    first = h.excitation_at(w)
    assert h.excitation_at(w.copy()) is first or np.shares_memory(h.excitation_at(w.copy()), first)
    with pytest.raises(ValueError):
        first[0] = 1.0  # shared: read-only
