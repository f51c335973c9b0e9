"""IRFs, Ogilvie round trip, state-space fit, natural period: analytic references."""

import numpy as np
import pytest

from oswec_ros.hydro.coefficients import HingeHydro
from oswec_ros.hydro.interpolate import damping_tail
from oswec_ros.hydro.irf import excitation_irf, fit_state_space, ogilvie_round_trip, radiation_irf

ALPHA = 0.4  # [1/s]


def kernel(t, alpha=ALPHA):
    return (1 - alpha * t) * np.exp(-alpha * t)


def exp_pair(w, alpha=ALPHA):
    """K(t) = (1 - alpha t) exp(-alpha t) (B(0) = int K = 0, as a radiation damping)  <->
    B(w) = 2 alpha w^2 / (alpha^2 + w^2)^2,  A(w) - A_inf = (alpha^2 - w^2) / (alpha^2 + w^2)^2."""
    d = (alpha ** 2 + w ** 2) ** 2
    return 2 * alpha * w ** 2 / d, (alpha ** 2 - w ** 2) / d


def test_radiation_irf_of_gaussian_damping():
    # B = w^2 exp(-w^2/a^2) -> K = (2/pi) (a sqrt(pi)/2) (a^2/2) (1 - a^2 t^2/2) exp(-a^2 t^2/4)
    a = 1.5
    w = np.linspace(0.05, 8.0, 200)
    t = np.linspace(0, 10, 101)
    k = radiation_irf(w, w ** 2 * np.exp(-(w / a) ** 2), t, tail=False, n_fine=8000)
    ref = (2 / np.pi) * (a * np.sqrt(np.pi) / 2) * (a ** 2 / 2) * (1 - (a * t) ** 2 / 2) * np.exp(-(a * t) ** 2 / 4)
    assert np.max(np.abs(k - ref)) < 2e-3 * ref[0]


def test_tail_recovers_power_law():
    w = np.linspace(0.1, 5.0, 60)
    b, _ = exp_pair(w)
    c, p = damping_tail(w, b)
    assert p == pytest.approx(2.0, abs=0.05)  # 2 alpha w^2/(alpha^2 + w^2)^2 ~ 2 alpha w^-2
    c2, p2 = damping_tail(w, -b)  # coupling terms keep their sign
    assert c2 == pytest.approx(-c) and p2 == pytest.approx(p)


def test_kernel_and_ogilvie_round_trip_against_closed_form():
    w = np.linspace(0.05, 5.0, 60)
    b, da = exp_pair(w)
    a_inf = 3.0
    t = np.arange(0, 60, 0.05)
    k_tail = radiation_irf(w, b, t)
    k_cut = radiation_irf(w, b, t, tail=False)
    ref = kernel(t)
    err_tail = np.max(np.abs(k_tail - ref))
    err_cut = np.max(np.abs(k_cut - ref))
    # the tail matters; what is left is B beyond omega_tail = 20 rad/s: (2/pi) 2 alpha / 20 = 0.025 at t = 0
    assert err_tail < 0.03 and err_tail < 0.3 * err_cut
    rt = ogilvie_round_trip(t, k_tail, w, a_inf + da, b, a_inf)
    # B back from K within 0.5 % of its peak; A within 1 % from 0.2 rad/s up, 3 % at 0.05 rad/s
    # (the 1/w of the Ogilvie formula amplifies the kernel's small errors at low frequency)
    assert rt.error_damping < 0.005 and rt.error_added_mass < 0.03
    hi = w >= 0.2
    assert np.max(np.abs(rt.added_mass - (a_inf + da))[hi]) < 0.01 * np.max(np.abs(a_inf + da))
    assert np.median(rt.added_mass_inf_estimates) == pytest.approx(a_inf, rel=0.01)


def test_excitation_irf_of_a_delayed_pulse():
    # X(w) = exp(-w^2/a^2) exp(-i w tau) (e^{+iwt}) -> f(t) = (a/(2 sqrt(pi))) exp(-a^2 (t - tau)^2 / 4)
    a, tau = 2.0, 3.0
    w = np.linspace(1e-3, 12.0, 400)
    x = np.exp(-(w / a) ** 2) * np.exp(-1j * w * tau)
    t = np.linspace(-10, 10, 201)
    f = excitation_irf(w, x, t, n_fine=6000)
    ref = a / (2 * np.sqrt(np.pi)) * np.exp(-(a * (t - tau)) ** 2 / 4)
    assert np.max(np.abs(f - ref)) < 5e-3 * ref.max()
    assert t[np.argmax(f)] == pytest.approx(tau, abs=0.1)  # peak at +tau: e^{+iwt} convention
    f2 = excitation_irf(w, np.stack([x, 2 * x], axis=1), t, n_fine=6000)
    assert f2.shape == (201, 2) and np.allclose(f2[:, 1], 2 * f2[:, 0])


def test_state_space_fit_of_a_damped_oscillation():
    t = np.arange(0, 40, 0.05)
    k = 2.0e6 * np.exp(-0.3 * t) * np.cos(1.1 * t)  # exactly order 2, poles -0.3 +- 1.1 i
    ss = fit_state_space(t, k)
    assert ss.order == 2 and ss.r2 > 0.9999 and ss.stable
    poles = np.sort_complex(np.linalg.eigvals(ss.A))
    assert np.allclose(poles, [-0.3 - 1.1j, -0.3 + 1.1j], atol=1e-3)
    assert np.allclose(ss.impulse_response(t), k, atol=1e-3 * 2e6)
    zero = fit_state_space(t, 0 * t)
    assert zero.order == 0


def _hinge(omega, a, c, i):
    n = len(omega)
    z = np.zeros(n)
    return HingeHydro(omega=omega, added_mass=a, radiation_damping=z, added_mass_inf=float(a[-1]),
                      excitation=np.zeros((n, 1), complex), wave_direction=np.zeros(1), added_mass_surge=z,
                      radiation_damping_surge=z, added_mass_surge_inf=0.0, excitation_surge=np.zeros((n, 1), complex),
                      hydrostatic_stiffness=c, inertia_hinge=i, water_depth=10.9, rho=1000.0, g=9.81,
                      flap_width=18.0, hinge_z=-8.9, flap_top_z=1.0)


def test_natural_period_self_consistent():
    w = np.linspace(0.05, 5, 200)
    c, i = 6.44e6, 5.025e6
    h = _hinge(w, np.full(200, 40e6), c, i)  # constant A: closed form
    tn, wn, an = h.natural_mode()
    assert tn == pytest.approx(2 * np.pi * np.sqrt((i + 40e6) / c), rel=1e-9)
    a = 40e6 + 20e6 * np.exp(-(w - 0.4) ** 2)  # frequency-dependent A: the fixed point must hold
    h_a = _hinge(w, a, c, i)
    tn, wn, an = h_a.natural_mode()
    assert an == pytest.approx(float(h_a.added_mass_at(wn)), rel=1e-12)  # the database's own curve
    assert an == pytest.approx(40e6 + 20e6 * np.exp(-(wn - 0.4) ** 2), rel=1e-6)  # ... is the true A there
    assert tn == pytest.approx(2 * np.pi * np.sqrt((i + an) / c), rel=1e-8)
    assert np.isnan(_hinge(w, a, -1.0, i).natural_mode()[0])  # no restoring: no natural period
