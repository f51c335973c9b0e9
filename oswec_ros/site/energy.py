"""Omnidirectional wave power J per metre of crest (IEC TS 62600-101, section 6).

``J = rho g sum_i c_g(f_i, d) S(f_i) df_i`` [W/m] for a spectrum of the
record's Hm0 and period in its water depth d. For a fixed spectral shape
(PM/Bretschneider or JONSWAP of given gamma) the integral is self-similar:

    J = rho g^2 Hm0^2 Tp / (2 pi) * G(mu),   mu = wp^2 d / g,  wp = 2 pi / Tp,

with ``G(mu) = int Q(x^2 mu) s(x) / x dx`` where ``s(x)`` is the
dimensionless shape (S(w) = Hm0^2 / wp * s(w / wp), normalised to m0 = Hm0^2 / 16) and ``Q = c_g w / g`` depends
only on w^2 d / g. ``G`` is tabulated once per shape by solving the dispersion
relation (vectorised, :func:`oswec_ros.waves.wave_number`) on a 2-D grid, so
millions of records cost one interpolation each. The deep-water limit gives
the IEC check ``J = rho g^2 Hm0^2 Te / (64 pi)``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.integrate import trapezoid
from scipy.interpolate import CubicSpline

from ..waves import energy_period_factor, group_velocity, spectrum_function

# mu = wp^2 d / g spans 1e-5 (a 1 m depth at Tp = 20 s is 1e-2) to 1e3 (deep for every
# frequency that carries energy). G is computed exactly (trapezoid on _X) on 241 nodes,
# resampled by a cubic spline to 4000 for np.interp: < 1e-6 relative (tests check it
# against scipy quadrature), and the table costs ~0.1 s once per shape.
_LN_MU_NODES = np.linspace(np.log(1e-5), np.log(1e3), 241)
_LN_MU = np.linspace(_LN_MU_NODES[0], _LN_MU_NODES[-1], 4000)
_X = np.geomspace(0.3, 40.0, 2000)  # w / wp: PM variance outside is < 1e-7 of m0


@lru_cache(maxsize=8)
def _similarity_table(spectrum: str, gamma: float) -> tuple[np.ndarray, float]:
    """G(mu) on the _LN_MU grid and its deep-water value, for a shape."""
    # Hm0 = 4 sqrt(m0) by definition: normalise the shape to m0 = 1/16 exactly (JONSWAP's
    # C(gamma) is only within 1 %), so that J matches the deep-water check for every shape
    s = spectrum_function(spectrum, 1.0, 2.0 * np.pi, gamma)(_X)
    shape = s / (16.0 * trapezoid(s, _X))
    mu = np.exp(_LN_MU_NODES)[:, None]
    # with wp = 1 and g = 1 the depth equals mu and Q = c_g x
    q = group_velocity(_X[None, :], mu, 1.0) * _X[None, :]
    nodes = trapezoid(q * shape / _X, _X, axis=1)
    deep = trapezoid(0.5 * shape / _X, _X)
    return CubicSpline(_LN_MU_NODES, nodes)(_LN_MU), float(deep)


def energy_flux(hm0, tp, depth, *, rho: float, g: float, spectrum: str = "pm",
                gamma: float = 3.3):
    """J [W/m] of records with Hm0 [m], Tp [s] and depth [m] (inf or NaN = deep water).

    Arrays broadcast; vectorised (one interpolation per record).
    """
    hm0, tp, depth = (np.asarray(v, float) for v in (hm0, tp, depth))
    table, deep = _similarity_table(spectrum, float(gamma))
    with np.errstate(divide="ignore", invalid="ignore"):
        mu = (2.0 * np.pi) ** 2 * depth / (g * tp * tp)
        # linear interpolation on the uniform ln(mu) grid by direct indexing (no search)
        pos = (np.log(mu) - _LN_MU[0]) * ((_LN_MU.size - 1) / (_LN_MU[-1] - _LN_MU[0]))
        finite = pos < _LN_MU.size - 1  # False for NaN, inf and deep water
        pos = np.clip(np.where(finite, pos, 0.0), 0.0, _LN_MU.size - 1 - 1e-9)
    i = pos.astype(np.intp)
    frac = pos - i
    big = np.where(finite, table[i] + frac * (table[i + 1] - table[i]), deep)
    return rho * g * g * hm0 * hm0 * tp / (2.0 * np.pi) * big


def energy_flux_deep(hm0, te, *, rho: float, g: float):
    """Deep-water J = rho g^2 Hm0^2 Te / (64 pi) [W/m] (any spectral shape)."""
    hm0, te = np.asarray(hm0, float), np.asarray(te, float)
    return rho * g * g * hm0 * hm0 * te / (64.0 * np.pi)


def energy_flux_spectrum(omega, s, depth, *, rho: float, g: float):
    """J [W/m] of a discretised spectrum S(w) [m^2 s/rad] on ``omega`` [rad/s] in ``depth`` [m].

    The IEC sum rho g sum c_g S dw (trapezoidal weights), for user spectra.
    """
    omega, s = np.asarray(omega, float), np.asarray(s, float)
    return rho * g * trapezoid(group_velocity(omega, depth, g) * s, omega)


def periods(tp, te, spectrum: str = "pm", gamma: float = 3.3):
    """Fill Tp from Te and Te from Tp [s] with the shape's factor Te = alpha Tp."""
    alpha = energy_period_factor(spectrum, gamma)
    tp, te = np.asarray(tp, float), np.asarray(te, float)
    return np.where(np.isnan(tp), te / alpha, tp), np.where(np.isnan(te), alpha * tp, te)
