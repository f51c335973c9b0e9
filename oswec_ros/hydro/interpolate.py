"""The one interpolant of the hydro coefficients over frequency (numpy; scipy's cubic spline).

Every coefficient at a frequency other than the BEM's own comes from here: the radiation
kernel's fine grid (:func:`oswec_ros.hydro.irf.fine_damping`), the excitation of the time
domain and of its impulse response, the frequency domain (:mod:`oswec_ros.frequency`), the
theoretical limits, the controllers' tuning, the flap design and the validation. So a bound
and the plant it bounds read the same B(w): a controller cannot "beat" |F|^2 / (8 B) because
the two were interpolated differently (the linear and the spline curves of the shipped flap
differ by 1.3 % at 0.785 rad/s and 3.5 % at 0.5 rad/s on its 0.084 rad/s grid).

The method, for each coefficient (each element of a matrix of coefficients on its own):

- inside the band, a cubic spline (scipy's ``CubicSpline``, not-a-knot) through the BEM values:
  it follows a damping peak that linear interpolation cuts (about 1 % of the Ogilvie round
  trip at 60 frequencies). Tried on the shipped flap's 60 frequencies, every second or fourth
  one left out and interpolated: the cubic spline's largest error over A, B and X is 0.26-0.29 %
  (every second) and 2.8-4.1 % (every fourth) of the coefficient's peak, Akima's 0.33-1.4 % and
  3.8-4.1 %, PCHIP's 1.2-1.6 % and 5.6-12 %, linear's 2.6-3.5 % and 9.8-12 %. Fewer than 3
  points: linear;
- radiation damping B(w): through B(0) = 0 below the band, clipped at 0 where the data are
  non-negative (a diagonal term), and above the band a power-law tail ``B ~ c w^-p`` fitted
  to the band's top tenth (:func:`damping_tail`; a band cut at 5 rad/s still holds ~10 % of
  the flap's peak damping);
- added mass A(w): held at its end values outside the band;
- excitation X(w) (real and imaginary parts): zero outside the band (nothing is known there).

A :class:`Curve` is built once per coefficient (a spline costs ~0.1-1 ms to build, ~0.1 us
per point to evaluate) and keeps its last few evaluations: a sweep's runs share their sea's
frequencies, so each run's excitation is a look-up.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

_KEEP = 8  # evaluations a curve keeps (distinct frequency sets)
_CACHED_SIZE = 16  # frequency sets of at least this many are kept


def damping_tail(omega, damping, *, fit_fraction: float = 0.1):
    """Fit ``B ~ c w^-p`` to the top ``fit_fraction`` of the band.

    Returns ``(c, p)``; ``p`` is clipped to [1, 8] (radiation damping decays
    at least like 1/w at high frequency). The fit is on |B| when the top of
    the band has one sign (c then carries it, for coupling terms); a tail
    that changes sign gives c = 0.
    """
    omega = np.asarray(omega, float)
    damping = np.asarray(damping, float)
    n = min(len(omega), max(3, int(round(fit_fraction * len(omega)))))
    w, b = omega[-n:], damping[-n:]
    sign = np.sign(b[-1])
    if len(w) < 2 or sign == 0 or np.any(np.sign(b) != sign):
        return 0.0, 1.0
    slope, _ = np.polyfit(np.log(w), np.log(np.abs(b)), 1)
    p = float(np.clip(-slope, 1.0, 8.0))
    c = float(b[-1] * w[-1] ** p)  # anchored on the last BEM value: continuous tail
    return c, p


class Curve:
    """One coefficient (nw,) or (nw, ...) over frequency; ``curve(omega)`` -> (len(omega), ...).

    ``kind``: 'damping' (through 0 at w = 0, non-negative columns clipped, power-law tail
    above the band; ``tail`` False: zero there), 'added_mass' (held at the band's ends) or
    'excitation' (complex; zero outside the band). See the module docstring.
    """

    def __init__(self, omega, values, kind: str, *, tail: bool = True):
        if kind not in ("damping", "added_mass", "excitation"):
            raise ValueError(f"unknown curve kind {kind!r}")
        self.kind, self.tail = kind, tail
        self.omega = np.asarray(omega, float)
        values = np.asarray(values)
        self.shape = values.shape[1:]
        cols = values.reshape(values.shape[0], -1)
        if kind == "excitation":
            cols = np.concatenate([cols.real, cols.imag], axis=1)
        cols = cols.astype(float)
        if kind == "damping":
            self.clip = np.all(cols >= 0, axis=0)
            self.tail_c, self.tail_p = np.array([damping_tail(self.omega, c) for c in cols.T]).reshape(-1, 2).T
        self.grid, cols = self._knots(cols)
        self.spline = _spline(self.grid, cols)
        self._cache: OrderedDict = OrderedDict()

    def _knots(self, cols):
        if self.kind == "damping" and self.omega[0] > 0:  # anchored: B(0) = 0
            return np.concatenate([[0.0], self.omega]), np.vstack([np.zeros((1, cols.shape[1])), cols])
        return self.omega, cols

    def __call__(self, omega) -> np.ndarray:
        omega = np.asarray(omega, float)
        if omega.size < _CACHED_SIZE:  # a point or a few: evaluated, not kept (they would push out a sea's)
            return self._evaluate(omega.ravel()).reshape(omega.shape + self.shape)
        key = (omega.shape, omega.tobytes())
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = self._evaluate(omega.ravel()).reshape(omega.shape + self.shape)
            hit.setflags(write=False)  # shared by every caller of these frequencies
            if len(self._cache) > _KEEP:
                self._cache.popitem(last=False)
        return hit

    def _evaluate(self, w: np.ndarray) -> np.ndarray:
        lo, hi = self.grid[0], self.grid[-1]
        if self.kind == "added_mass":
            return self.spline(np.clip(w, lo, hi))
        inside = (w >= lo) & (w <= hi)
        out = np.zeros((w.size, self.spline.n_columns))
        out[inside] = self.spline(w[inside])
        if self.kind == "excitation":
            half = out.shape[1] // 2
            return out[:, :half] + 1j * out[:, half:]
        out[inside] = np.where(self.clip, np.clip(out[inside], 0.0, None), out[inside])
        above = w > hi
        if self.tail and np.any(above):
            out[above] = self.tail_c * w[above, None] ** (-self.tail_p)
        return out


class _Linear:
    """Linear interpolation (fewer than 3 knots), the spline's interface."""

    def __init__(self, grid, cols):
        self.grid, self.cols, self.n_columns = grid, cols, cols.shape[1]

    def __call__(self, w):
        return np.stack([np.interp(w, self.grid, c) for c in self.cols.T], axis=-1)


class _Cubic:
    """scipy's cubic spline (not-a-knot) over the columns."""

    def __init__(self, grid, cols):
        from scipy.interpolate import CubicSpline
        self.spline, self.n_columns = CubicSpline(grid, cols, axis=0), cols.shape[1]

    def __call__(self, w):
        return self.spline(w)


def _spline(grid, cols):
    return _Cubic(grid, cols) if grid.size >= 3 else _Linear(grid, cols)


def damping_curve(omega, damping, at, *, tail: bool = True) -> np.ndarray:
    """Radiation damping (nw,) or (nw, ...) [N m s/rad] at ``at`` [rad/s] >= 0 (one evaluation of a
    :class:`Curve`; a coefficient used more than once keeps its Curve, as HingeHydro does)."""
    return Curve(omega, damping, "damping", tail=tail)(at)
