"""Power, energy flux and capture factor against closed forms."""

import math

import numpy as np
import pytest

from oswec_ros.power import (PowerMeter, absorbed_power, capture_factor, capture_width, cumulative_energy,
                             incident_energy_flux, running_mean, summarize)
from oswec_ros.waves import WaveField, regular_wave


def test_absorbed_power_sign():
    assert absorbed_power(-3.0, 2.0) == 6.0  # a damper torque opposing the motion absorbs


def test_incident_energy_flux_deep_and_shallow_water():
    rho, g, h, t = 1025.0, 9.81, 2.0, 8.0
    deep = incident_energy_flux(regular_wave(h, t), water_depth=math.inf, rho=rho, g=g)
    assert deep == pytest.approx(rho * g**2 * h**2 * t / (32 * math.pi), rel=1e-9)
    # shallow water: c_g -> sqrt(g d)
    long_wave = regular_wave(0.5, 200.0)
    shallow = incident_energy_flux(long_wave, water_depth=2.0, rho=rho, g=g)
    assert shallow == pytest.approx(0.5 * rho * g * 0.25**2 * math.sqrt(g * 2.0), rel=1e-3)


def test_incident_energy_flux_of_components_adds_up():
    wave = WaveField(omega=np.array([0.6, 0.9]), amplitude=np.array([0.5, 0.3]), phase=np.zeros(2))
    parts = [incident_energy_flux(regular_wave(2 * a, 2 * math.pi / w), water_depth=10.9, rho=1000.0, g=9.81)
             for w, a in zip(wave.omega, wave.amplitude)]
    assert incident_energy_flux(wave, water_depth=10.9, rho=1000.0, g=9.81) == pytest.approx(sum(parts))


def test_summary_of_a_sinusoidal_power():
    """P = P0 sin^2(w t): mean P0 / 2 over whole periods; the study's per-step capture factor
    averaged over a run that includes a quiet start is lower."""
    t = np.linspace(0.0, 100.0, 10001)
    p = np.where(t >= 20.0, 2.0e5 * np.sin(2 * math.pi * t / 8.0) ** 2, 0.0)
    s = summarize(t, p, flux=2.0e4, width=18.0, window_start=20.0)
    assert s.mean_power == pytest.approx(1.0e5, rel=1e-4)
    assert s.capture_width == pytest.approx(5.0, rel=1e-4)
    assert s.capture_factor == pytest.approx(5.0 / 18.0, rel=1e-4)
    assert s.incident_power == pytest.approx(3.6e5)
    assert s.capture_factor_series_mean == pytest.approx(np.mean(p) / 3.6e5)
    assert s.capture_factor_series_mean < s.capture_factor
    assert s.energy_total == pytest.approx(1.0e5 * 80.0, rel=1e-4)


def test_summary_sums_are_the_trapezoid_rule_on_uneven_steps():
    """The one-pass sums = scipy's trapezoid over the window and the whole run (round-off), the
    window from the first sample at or after window_start."""
    from scipy.integrate import trapezoid
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.15, 500))
    p = rng.uniform(-1e4, 5e4, 500)
    s = summarize(t, p, flux=1.0e4, width=10.0, window_start=20.0)
    sel = t >= 20.0
    assert s.window_start == t[sel][0] and s.window_end == t[-1]
    assert s.energy == pytest.approx(trapezoid(p[sel], t[sel]), rel=1e-13)
    assert s.energy_total == pytest.approx(trapezoid(p, t), rel=1e-13)
    assert s.mean_power == pytest.approx(trapezoid(p[sel], t[sel]) / (t[-1] - t[sel][0]), rel=1e-13)
    assert s.capture_factor_series_mean == pytest.approx(np.mean(p) / 1.0e5, rel=1e-13)
    assert math.isnan(summarize(t, np.where(t > 30.0, np.nan, p), flux=1.0, width=1.0, window_start=20.0).mean_power)


def test_summary_refuses_times_out_of_order_and_mismatched_series():
    t = np.arange(10.0)
    with pytest.raises(ValueError, match="ascending"):
        summarize(t[::-1].copy(), np.ones(10), flux=1.0, width=1.0, window_start=0.0)
    with pytest.raises(ValueError, match="one length"):
        summarize(t, np.ones(9), flux=1.0, width=1.0, window_start=0.0)


def test_summary_window_must_hold_samples():
    with pytest.raises(ValueError, match="analysis window"):
        summarize(np.arange(10.0), np.ones(10), flux=1.0, width=1.0, window_start=50.0)


def test_no_incident_energy_gives_nan_not_garbage():
    assert math.isnan(capture_width(10.0, 0.0))
    assert math.isnan(capture_factor(10.0, 0.0, 18.0))


def test_power_meter_matches_batch():
    t = np.arange(0.0, 50.0, 0.1)
    p = 1e4 * (1 + np.sin(t))
    meter = PowerMeter()
    means = [meter.update(tk, pk)[0] for tk, pk in zip(t, p)]
    np.testing.assert_allclose(means, running_mean(t, p), rtol=1e-12)
    assert meter.energy == pytest.approx(cumulative_energy(t, p)[-1], rel=1e-12)
    with pytest.raises(ValueError, match="increasing time"):
        meter.update(10.0, 1.0)


def test_summary_refuses_nan_times():
    t = np.arange(10.0)
    t[4] = np.nan
    with pytest.raises(ValueError, match="ascending numbers"):
        summarize(t, np.ones(10), flux=1.0, width=1.0, window_start=0.0)


def test_max_abs_of_a_strided_column_is_numpys_and_propagates_nan():
    from oswec_ros.power import max_abs
    rows = np.random.default_rng(5).normal(size=(400, 20)) * 1e5
    assert max_abs(rows[:, 7]) == float(np.max(np.abs(rows[:, 7])))
    rows[123, 7] = np.nan
    assert math.isnan(max_abs(rows[:, 7]))
