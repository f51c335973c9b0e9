"""Spectra, dispersion, seeded realisations and imports (oswec_ros.waves)."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from oswec_ros import waves as W

G = 9.81


# ----------------------------------------------------------------- dispersion
@pytest.mark.parametrize("depth", [0.5, 10.9, 200.0])
def test_wave_number_solves_dispersion_against_brentq(depth):
    omega = np.geomspace(0.01, 8.0, 60)
    k = W.wave_number(omega, depth, G)
    ref = [brentq(lambda kk: G * kk * np.tanh(kk * depth) - w**2, 1e-12, 1e3, xtol=1e-16) for w in omega]
    np.testing.assert_allclose(k, ref, rtol=1e-12)


def test_wave_number_limits_and_broadcast():
    assert W.wave_number(2.0, np.inf, G) == pytest.approx(4.0 / G)
    # shallow limit k = w / sqrt(g d)
    assert W.wave_number(1e-3, 1.0, G) == pytest.approx(1e-3 / np.sqrt(G), rel=1e-6)
    assert W.wave_number(0.0, 10.0) == 0.0
    assert W.wave_number(np.ones((3, 1)), np.array([5.0, 10.0])).shape == (3, 2)
    with pytest.raises(ValueError, match="depth > 0"):
        W.wave_number(1.0, -2.0)


def test_group_velocity_against_numerical_derivative():
    depth = 10.9
    k = np.geomspace(1e-3, 5.0, 40)
    omega_of_k = lambda kk: np.sqrt(G * kk * np.tanh(kk * depth))
    h = 1e-6 * k
    cg_ref = (omega_of_k(k + h) - omega_of_k(k - h)) / (2 * h)
    np.testing.assert_allclose(W.group_velocity(omega_of_k(k), depth, G), cg_ref, rtol=1e-6)


def test_group_velocity_limits():
    assert W.group_velocity(2.0, np.inf, G) == pytest.approx(G / 4.0)
    assert W.group_velocity(50.0, 10.0, G) == pytest.approx(G / 100.0)  # deep in finite depth
    assert W.group_velocity(1e-4, 3.0, G) == pytest.approx(np.sqrt(G * 3.0), rel=1e-6)


# ------------------------------------------------------------------- spectra
@pytest.mark.parametrize("hs,tp", [(1.0, 4.0), (2.5, 8.0)])
def test_pm_m0_is_hs2_over_16(hs, tp):
    m0, _ = quad(lambda w: W.pierson_moskowitz(w, hs, tp), 0, np.inf, limit=200)
    assert m0 == pytest.approx(hs**2 / 16, rel=1e-8)


@pytest.mark.parametrize("gamma,tol", [(1.0, 1e-8), (2.0, 0.01), (3.3, 0.01), (5.0, 0.01), (7.0, 0.02)])
def test_jonswap_m0_near_hs2_over_16_and_peak(gamma, tol):
    hs, tp = 1.2, 5.0
    wp = 2 * np.pi / tp
    m0 = sum(quad(lambda w: W.jonswap(w, hs, tp, gamma), a, b, limit=400)[0] for a, b in [(0, wp), (wp, np.inf)])
    assert m0 == pytest.approx(hs**2 / 16, rel=tol)
    w = np.linspace(0.5, 3.0, 20001)
    assert w[np.argmax(W.jonswap(w, hs, tp, gamma))] == pytest.approx(2 * np.pi / tp, abs=2e-3)


def test_jonswap_gamma_one_is_pm_and_bad_gamma():
    w = np.linspace(0.2, 4, 50)
    np.testing.assert_allclose(W.jonswap(w, 1.0, 4.0, 1.0), W.pierson_moskowitz(w, 1.0, 4.0))
    with pytest.raises(ValueError, match="gamma"):
        W.jonswap(w, 1.0, 4.0, 0.5)


@pytest.mark.parametrize("hs,tp", [(np.nan, 4.0), (-1.0, 4.0), (1.0, 0.0)])
def test_spectrum_rejects_bad_sea_state(hs, tp):
    with pytest.raises(ValueError, match="positive"):
        W.pierson_moskowitz(np.array([1.0]), hs, tp)


def test_energy_period_factor_closed_form_vs_quadrature():
    s = W.spectrum_function("pm", 1.0, 7.0)
    te = 2 * np.pi * W.spectral_moment(s, -1) / W.spectral_moment(s, 0)
    assert W.energy_period_factor("pm") == pytest.approx(te / 7.0, rel=1e-8)
    assert W.energy_period_factor("pm") == pytest.approx(0.8572, abs=1e-4)
    assert W.energy_period_factor("jonswap", 3.3) == pytest.approx(0.9033, abs=1e-3)


# ---------------------------------------------------------------------- ramp
def test_ramp_values_and_smoothness():
    tr = 100.0
    assert W.ramp(np.array([-5.0, 0.0, 50.0, 100.0, 300.0]), tr).tolist() == pytest.approx([0, 0, 0.5, 1, 1])
    t = np.linspace(0, 150, 15001)
    r = W.ramp(t, tr)
    assert np.all(np.diff(r) >= 0)
    slope = np.diff(r) / np.diff(t)
    assert slope.max() == pytest.approx(np.pi / (2 * tr), rel=1e-4)  # at t_r / 2
    assert slope[t[:-1] > tr - 0.01].max() < 1e-3 * slope.max()  # C1 at t_r: no kick to the flap
    assert np.all(slope[t[:-1] >= tr] == 0)
    assert np.all(W.ramp(t, 0.0) == 1.0)


# ----------------------------------------------------------- realisations
def test_regular_wave_elevation_after_ramp():
    f = W.regular_wave(2.5, 8.0, phase=0.3, ramp_time=100.0)
    t = np.linspace(100, 140, 41)
    np.testing.assert_allclose(f.elevation(t), 1.25 * np.cos(2 * np.pi / 8 * t + 0.3), atol=1e-12)
    assert f.elevation(0.0)[0] == 0.0


def test_elevation_at_is_a_travelling_wave():
    f = W.regular_wave(1.0, 5.0, ramp_time=0.0, water_depth=10.0)
    w = 2 * np.pi / 5
    c = w / W.wave_number(w, 10.0)
    t = np.linspace(0, 20, 11)
    np.testing.assert_allclose(f.elevation_at(t, 7.0), f.elevation(t - 7.0 / c), atol=1e-12)


def test_seeded_realisation_is_reproducible():
    a = W.irregular_wave(1.0, 4.0, seed=7)
    b = W.irregular_wave(1.0, 4.0, seed=7)
    c = W.irregular_wave(1.0, 4.0, seed=8)
    t = np.linspace(0, 300, 3001)
    np.testing.assert_array_equal(a.elevation(t), b.elevation(t))
    assert not np.allclose(a.elevation(t), c.elevation(t))
    assert a.seed == 7 and a.kind == "pm" and a.hs == 1.0 and a.tp == 4.0


@pytest.mark.parametrize("disc", ["fixed", "equal_energy"])
@pytest.mark.parametrize("spectrum", ["pm", "jonswap"])
def test_realisation_variance_matches_spectrum(disc, spectrum):
    hs, tp = 2.0, 6.0
    f = W.irregular_wave(hs, tp, spectrum=spectrum, discretisation=disc, n_components=300)
    m0 = W.spectral_moment(W.spectrum_function(spectrum, hs, tp), 0, f.meta["omega_min"], f.meta["omega_max"])
    assert f.m0 == pytest.approx(m0, rel=2e-3)
    if disc == "equal_energy":
        assert np.ptp(f.amplitude) == 0 and np.all(np.diff(f.omega) > 0)


@pytest.mark.parametrize("disc", ["fixed", "equal_energy"])
def test_time_series_hs_matches_target(disc):
    # 4 std of the elevation over ~an hour of sea, against the requested Hs (99.5 % band)
    f = W.irregular_wave(1.5, 5.0, n_components=400, ramp_time=0.0, seed=3, discretisation=disc)
    t = np.arange(0, 3600, 0.25)
    assert 4 * np.std(f.elevation(t)) == pytest.approx(1.5 * np.sqrt(0.995), rel=0.02)


def test_user_spectrum_callable_and_table(tmp_path):
    w = np.linspace(0.1, 8, 6000)
    s = W.pierson_moskowitz(w, 1.0, 4.0)
    path = tmp_path / "spec.csv"
    f_hz = w / (2 * np.pi)
    np.savetxt(path, np.column_stack([f_hz, s * 2 * np.pi]), delimiter=",", header="f,S_f", comments="")
    user = W.read_spectrum(path)
    np.testing.assert_allclose(user(w), s, rtol=1e-9, atol=1e-12 * s.max())
    field = W.irregular_wave(1.0, 4.0, spectrum=user, seed=1)
    ref = W.irregular_wave(1.0, 4.0, seed=1)
    np.testing.assert_allclose(field.amplitude, ref.amplitude, atol=1e-3 * ref.amplitude.max())
    assert field.m0 == pytest.approx(ref.m0, rel=1e-4)
    assert field.kind == "user"


def test_bad_spectrum_file(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("omega,S\n0.5,0.1\n0.6,oops\n")
    with pytest.raises(ValueError, match="line 3"):
        W.read_spectrum(p)
    p.write_text("x,y\n1,2\n")
    with pytest.raises(ValueError, match="missing column"):
        W.read_spectrum(p)


def test_measured_elevation_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    t = 10.0 + 0.1 * np.arange(1000)
    eta = 0.2 + rng.normal(0, 0.3, t.size)
    path = tmp_path / "eta.csv"
    np.savetxt(path, np.column_stack([t, eta]), delimiter=",", header="time,eta", comments="")
    f = W.read_elevation(path)
    np.testing.assert_allclose(f.elevation(t - t[0]), eta - eta.mean(), atol=1e-10)
    assert f.meta["mean"] == pytest.approx(eta.mean()) and f.kind == "measured"
    with pytest.raises(ValueError, match="uniform"):
        W.wave_from_elevation(np.r_[0, 1, 3, 4.0], np.zeros(4))


@pytest.mark.parametrize("kwargs,match", [
    ({"spectrum": "bogus"}, "unknown spectrum"),
    ({"discretisation": "random"}, "unknown discretisation"),
    ({"omega_min": 3.0, "omega_max": 1.0}, "omega_min"),
])
def test_irregular_wave_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        W.irregular_wave(1.0, 4.0, **kwargs)
