"""Sea states: dispersion, spectra, seeded irregular realisations, the ramp, surface elevation.

Convention (used by every module): a wave field is a sum of components
``eta(t, x) = ramp(t) * sum_j a_j cos(w_j t - k_j x + phi_j)``, i.e.
``Re{a_j exp(i (w_j t + phi_j))}`` at the flap (x = 0). Amplitudes ``a_j`` [m],
frequencies ``w_j`` [rad/s], phases ``phi_j`` [rad], direction [rad] (0 =
waves travelling towards +x, head seas on the flap).

Spectra are one-sided variance densities in angular frequency, ``S(w)``
[m^2 s/rad], so that ``m0 = int S dw = Hs^2 / 16``. The shapes are the
IEC TS 62600-2 (Annex) forms: Pierson-Moskowitz / Bretschneider in terms of
Hs and Tp, and JONSWAP with the normalising factor ``C = 1 - 0.287 ln(gamma)``
and peak widths sigma = 0.07 (w <= wp), 0.09 (w > wp).

References: IEC TS 62600-2:2019 Annex; IEC TS 62600-101:2015 section 6;
Fenton & McKee (1990), Coastal Eng. 14, 499-513 (explicit dispersion).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.integrate import quad
from scipy.special import gamma as gamma_fn

Spectrum = Callable[[np.ndarray], np.ndarray]


# ------------------------------------------------------------------ dispersion
def wave_number(omega, depth=float("inf"), g: float = 9.81):
    """Wave number k [rad/m] of linear waves: ``w^2 = g k tanh(k d)``.

    ``omega`` [rad/s] and ``depth`` [m] broadcast together (``inf`` = deep water).
    Vectorised: the Fenton & McKee explicit approximation (error < 2 %) then
    three Newton steps, which reach machine precision for every ``k d``.
    """
    omega, depth = np.broadcast_arrays(np.asarray(omega, float), np.asarray(depth, float))
    if np.any(omega < 0) or np.any(depth <= 0):
        raise ValueError("wave_number needs omega >= 0 [rad/s] and depth > 0 [m]")
    k_deep = omega**2 / g
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        kd0 = k_deep * depth
        kd = kd0 / np.tanh(kd0**0.75) ** (2.0 / 3.0)
        for _ in range(3):
            t = np.tanh(kd)
            # f(kd) = kd tanh(kd) - kd0, f' = tanh + kd (1 - tanh^2)
            kd = kd - (kd * t - kd0) / (t + kd * (1.0 - t * t))
        k = kd / depth
    # deep water (tanh = 1 to double precision beyond kd0 = 20) and w = 0
    k = np.where(~np.isfinite(depth) | (kd0 > 20.0), k_deep, k)
    return np.where(omega == 0, 0.0, k)


def group_velocity(omega, depth=float("inf"), g: float = 9.81):
    """Group velocity c_g [m/s] of linear waves at ``omega`` [rad/s] in ``depth`` [m].

    ``c_g = (w / k) (1 + 2 k d / sinh(2 k d)) / 2``; ``g / (2 w)`` in deep water and
    ``sqrt(g d)`` in the shallow limit.
    """
    omega, depth = np.broadcast_arrays(np.asarray(omega, float), np.asarray(depth, float))
    k = wave_number(omega, depth, g)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        two_kd = 2.0 * k * depth
        # 2kd / sinh(2kd) written with exp(-2kd) so that it tends to 0, not NaN, for large kd
        e = np.exp(-two_kd)
        ratio = np.where(two_kd > 1e-6, 2.0 * two_kd * e / (1.0 - e * e), 1.0)
        ratio = np.where(np.isfinite(depth), ratio, 0.0)
        cg = 0.5 * (omega / k) * (1.0 + ratio)
    shallow = np.sqrt(g * np.where(np.isfinite(depth), depth, 0.0))
    return np.where(omega == 0, shallow, cg)


# -------------------------------------------------------------------- spectra
def _check_sea_state(hs, tp):
    hs, tp = np.asarray(hs, float), np.asarray(tp, float)
    if np.any(~np.isfinite(hs)) or np.any(hs <= 0):
        raise ValueError(f"significant wave height Hs must be positive [m], got {hs!r}")
    if np.any(~np.isfinite(tp)) or np.any(tp <= 0):
        raise ValueError(f"peak period Tp must be positive [s], got {tp!r}")
    return hs, tp


def pierson_moskowitz(omega, hs, tp):
    """Pierson-Moskowitz (Bretschneider) spectrum S(w) [m^2 s/rad] (IEC TS 62600-2).

    ``S = 5/16 Hs^2 wp^4 / w^5 exp(-5/4 (wp / w)^4)``; omega [rad/s], hs [m], tp [s].
    Its zeroth moment is exactly Hs^2 / 16.
    """
    hs, tp = _check_sea_state(hs, tp)
    omega = np.asarray(omega, float)
    wp = 2.0 * np.pi / tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = 5.0 / 16.0 * hs**2 * wp**4 / omega**5 * np.exp(-1.25 * (wp / omega) ** 4)
    return np.where(omega > 0, s, 0.0)


def jonswap(omega, hs, tp, gamma: float = 3.3):
    """JONSWAP spectrum S(w) [m^2 s/rad] (IEC TS 62600-2 form).

    ``S = C(gamma) S_PM gamma^r``, ``r = exp(-(w - wp)^2 / (2 sigma^2 wp^2))``,
    sigma = 0.07 below and 0.09 above the peak, ``C = 1 - 0.287 ln(gamma)``
    (m0 within 1 % of Hs^2/16 for 1 <= gamma <= 5, 1.8 % at 7). gamma = 1 gives PM.
    """
    if not (1.0 <= gamma <= 10.0):
        raise ValueError(f"JONSWAP peak enhancement gamma must be in [1, 10], got {gamma!r}")
    omega = np.asarray(omega, float)
    wp = 2.0 * np.pi / np.asarray(tp, float)
    sigma = np.where(omega <= wp, 0.07, 0.09)
    r = np.exp(-((omega - wp) ** 2) / (2.0 * sigma**2 * wp**2))
    return (1.0 - 0.287 * np.log(gamma)) * pierson_moskowitz(omega, hs, tp) * gamma**r


SPECTRA: dict[str, Callable[..., np.ndarray]] = {"pm": pierson_moskowitz, "jonswap": jonswap}


def spectrum_function(kind: str, hs: float, tp: float, gamma: float = 3.3) -> Spectrum:
    """S(w) of a named shape ('pm' or 'jonswap') for one sea state."""
    if kind == "pm":
        _check_sea_state(hs, tp)
        return lambda w: pierson_moskowitz(w, hs, tp)
    if kind == "jonswap":
        _check_sea_state(hs, tp)
        return lambda w: jonswap(w, hs, tp, gamma)
    raise ValueError(f"unknown spectrum {kind!r}; known: {', '.join(SPECTRA)} or a callable S(omega)")


def spectral_moment(spectrum: Spectrum, n: int, omega_min: float = 0.0,
                    omega_max: float = np.inf) -> float:
    """n-th spectral moment ``m_n = int w^n S(w) dw`` [m^2 (rad/s)^n] by adaptive quadrature."""
    lo = max(omega_min, 1e-9) if n < 0 else omega_min
    val, _ = quad(lambda w: w**n * float(spectrum(np.array(w))), lo, omega_max, limit=400)
    return val


def energy_period_factor(kind: str = "pm", gamma: float = 3.3) -> float:
    """Te / Tp [-] of a spectral shape, Te = 2 pi m_{-1} / m0 (IEC TS 62600-101).

    PM: exactly ``Gamma(5/4) (5/4)^{-1/4}`` = 0.8572; JONSWAP gamma 3.3: 0.9033
    (by quadrature). Shape factors do not depend on Hs or Tp.
    """
    if kind == "pm":
        return float(gamma_fn(1.25) * 1.25**-0.25)
    s = spectrum_function(kind, 1.0, 1.0, gamma)
    return float(2.0 * np.pi * spectral_moment(s, -1) / spectral_moment(s, 0))


# ----------------------------------------------------------------------- ramp
def ramp(t, ramp_time: float):
    """Cosine ramp ``(1 - cos(pi t / t_r)) / 2`` for ``t < t_r``, 1 after [-].

    ``ramp_time`` [s]; 0 disables the ramp.
    """
    t = np.asarray(t, dtype=float)
    if ramp_time <= 0:
        return np.ones_like(t)
    r = 0.5 * (1.0 - np.cos(np.pi * np.clip(t, 0.0, ramp_time) / ramp_time))
    return r


# ----------------------------------------------------------------- wave field
@dataclass(frozen=True)
class WaveField:
    """A discretised wave field at the flap.

    Attributes
    ----------
    omega : (n,) array [rad/s]
    amplitude : (n,) array [m]   component amplitudes (not heights)
    phase : (n,) array [rad]
    direction : float [rad]
    ramp_time : float [s]
    kind : str                   'regular', 'pm', 'jonswap', 'user', 'measured'
    hs : float [m]               significant wave height (H for regular waves)
    tp : float [s]               peak period (T for regular waves)
    seed : int                   random seed of the phases (-1 when not random)
    water_depth : float [m]
    meta : dict                  discretisation, band, repeat period [s], ...
    """

    omega: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    direction: float = 0.0
    ramp_time: float = 100.0
    kind: str = "regular"
    hs: float = 0.0
    tp: float = 0.0
    seed: int = -1
    water_depth: float = float("inf")
    meta: dict = field(default_factory=dict)

    def ramp(self, t):
        """Ramp factor at times ``t`` [s] -> [-]."""
        return ramp(t, self.ramp_time)

    def elevation(self, t):
        """Surface elevation at the flap [m] at times ``t`` [s], ramp included."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return self._ramped_sum(t, np.outer(t, self.omega) + self.phase)

    def elevation_at(self, t, x: float, g: float = 9.81):
        """Surface elevation [m] at ``x`` [m] along the travel direction, times ``t`` [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = wave_number(self.omega, self.water_depth, g)
        return self._ramped_sum(t, np.outer(t, self.omega) - k * x + self.phase)

    def _ramped_sum(self, t, arg):
        """ramp(t) sum_j a_j cos(arg_j): a row-wise sum, not BLAS, so that an instant's value
        does not depend on which other instants are computed with it (BLAS blocks a matrix
        product by its shape: a twin's batched /sea_state would differ in the last bit)."""
        return self.ramp(t) * np.sum(np.cos(arg) * self.amplitude, axis=1)

    @property
    def m0(self) -> float:
        """Variance of the (ramped-up) elevation, sum a^2 / 2 [m^2]."""
        return float(np.sum(self.amplitude**2) / 2.0)


class SeaAtSteps:
    """The sea at the flap at the steps of a run (t_k = k dt [s]): elevation [m] (ramp included)
    and ramp [-] at step k, from :meth:`WaveField.elevation`, ``chunk`` steps at a time.

    What the plant publishes as /sea_state. The elevation is a row-wise sum, so a step's value
    does not depend on the chunk it was computed in: a run's sea is the same bits whatever its pace.
    """

    def __init__(self, wave: WaveField, dt: float, chunk: int = 256):
        self.wave, self.dt, self.chunk = wave, float(dt), int(chunk)
        self._first, self._elevation, self._ramp = None, [], []

    def at(self, step: int) -> tuple[float, float]:
        """(elevation [m], ramp [-]) at step ``step`` (>= 0)."""
        first = step - step % self.chunk
        if first != self._first:
            t = self.dt * np.arange(first, first + self.chunk)
            self._first = first
            self._elevation, self._ramp = self.wave.elevation(t).tolist(), self.wave.ramp(t).tolist()
        return self._elevation[step - first], self._ramp[step - first]


def regular_wave(height: float, period: float, *, phase: float = 0.0, direction: float = 0.0,
                 ramp_time: float = 100.0, water_depth: float = float("inf")) -> WaveField:
    """A regular wave of height ``height`` [m] (crest to trough) and period ``period`` [s]."""
    if not np.isfinite(height) or height <= 0:
        raise ValueError(f"wave height must be a positive number [m], got {height!r}")
    if not np.isfinite(period) or period <= 0:
        raise ValueError(f"wave period must be a positive number [s], got {period!r}")
    return WaveField(omega=np.array([2 * np.pi / period]), amplitude=np.array([height / 2]),
                     phase=np.array([phase]), direction=direction, ramp_time=ramp_time,
                     kind="regular", hs=height, tp=period, water_depth=water_depth)


def _fixed_bins(spectrum: Spectrum, omega_min: float, omega_max: float, n: int):
    """n equal bins; component at each bin centre, amplitude sqrt(2 S dw)."""
    dw = (omega_max - omega_min) / n
    w = omega_min + (np.arange(n) + 0.5) * dw
    return w, np.sqrt(2.0 * spectrum(w) * dw), 2.0 * np.pi / dw


def _equal_energy_bins(spectrum: Spectrum, omega_min: float, omega_max: float, n: int):
    """n bins of equal variance; component at each bin's centroid, amplitude sqrt(2 m0 / n)."""
    w_fine = np.linspace(omega_min, omega_max, 200 * n + 1)
    s_fine = spectrum(w_fine)
    # cumulative variance and first moment by the trapezoidal rule on the fine grid
    dm0 = 0.5 * (s_fine[1:] + s_fine[:-1]) * np.diff(w_fine)
    m0_cum = np.concatenate([[0.0], np.cumsum(dm0)])
    m1_cum = np.concatenate([[0.0], np.cumsum(dm0 * 0.5 * (w_fine[1:] + w_fine[:-1]))])
    if m0_cum[-1] <= 0:
        raise ValueError(f"spectrum has no energy between {omega_min} and {omega_max} rad/s")
    edges = np.linspace(0.0, m0_cum[-1], n + 1)
    m1_edges = np.interp(edges, m0_cum, m1_cum)
    w = np.diff(m1_edges) / np.diff(edges)
    return w, np.full(n, np.sqrt(2.0 * m0_cum[-1] / n)), float("inf")


DISCRETISATIONS = {"fixed": _fixed_bins, "equal_energy": _equal_energy_bins}


def wave_from_spectrum(spectrum: Spectrum, omega_min: float, omega_max: float, *,
                       seed: int = 0, n_components: int = 500, discretisation: str = "fixed",
                       ramp_time: float = 100.0, direction: float = 0.0,
                       water_depth: float = float("inf"), kind: str = "user",
                       hs: float | None = None, tp: float | None = None) -> WaveField:
    """A seeded irregular realisation of any spectrum ``S(w)`` [m^2 s/rad].

    Phases are uniform on [0, 2 pi) from ``numpy.random.default_rng(seed)``, so
    the same arguments give the same field. ``discretisation``: 'fixed' (equal
    bins, the wave groups repeat after ``meta['repeat_period']`` = 2 pi / dw [s]) or
    'equal_energy' (equal-variance bins, incommensurate frequencies, no repeat).
    ``hs``/``tp`` label the field; by default 4 sqrt(m0) and the spectral peak.
    """
    if discretisation not in DISCRETISATIONS:
        raise ValueError(f"unknown discretisation {discretisation!r}; known: {', '.join(DISCRETISATIONS)}")
    if not (0 <= omega_min < omega_max) or not np.isfinite(omega_max):
        raise ValueError(f"need 0 <= omega_min < omega_max < inf [rad/s], got {omega_min}, {omega_max}")
    if n_components < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    w, a, repeat = DISCRETISATIONS[discretisation](spectrum, omega_min, omega_max, n_components)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, n_components)
    if hs is None or tp is None:
        w_fine = np.linspace(max(omega_min, 1e-6), omega_max, 4001)
        s_fine = spectrum(w_fine)
        hs = 4.0 * np.sqrt(np.trapezoid(s_fine, w_fine)) if hs is None else hs
        tp = 2.0 * np.pi / w_fine[np.argmax(s_fine)] if tp is None else tp
    meta = {"discretisation": discretisation, "omega_min": omega_min, "omega_max": omega_max,
            "n_components": n_components, "repeat_period": repeat}
    return WaveField(omega=w, amplitude=a, phase=phase, direction=direction, ramp_time=ramp_time,
                     kind=kind, hs=float(hs), tp=float(tp), seed=seed, water_depth=water_depth,
                     meta=meta)


def irregular_wave(hs: float, tp: float, *, spectrum: str | Spectrum = "pm", gamma: float = 3.3,
                   seed: int = 0, n_components: int = 500, omega_min: float | None = None,
                   omega_max: float | None = None, discretisation: str = "fixed",
                   ramp_time: float = 100.0, direction: float = 0.0,
                   water_depth: float = float("inf")) -> WaveField:
    """A seeded irregular sea of significant height ``hs`` [m] and peak period ``tp`` [s].

    ``spectrum``: 'pm' (Pierson-Moskowitz / Bretschneider), 'jonswap' (with
    ``gamma``) or a callable ``S(omega)`` [m^2 s/rad]. The default band is
    [0.5, 4] wp (wp = 2 pi / tp), which holds 99.5 % of the PM variance.
    ``ramp_time`` [s] (the study: 100 s), ``direction`` [rad], ``water_depth`` [m].
    """
    hs_, tp_ = (float(v) for v in _check_sea_state(hs, tp))
    wp = 2.0 * np.pi / tp_
    s = spectrum if callable(spectrum) else spectrum_function(spectrum, hs_, tp_, gamma)
    kind = "user" if callable(spectrum) else spectrum
    return wave_from_spectrum(s, 0.5 * wp if omega_min is None else omega_min,
                              4.0 * wp if omega_max is None else omega_max,
                              seed=seed, n_components=n_components, discretisation=discretisation,
                              ramp_time=ramp_time, direction=direction, water_depth=water_depth,
                              kind=kind, hs=hs_, tp=tp_)


# -------------------------------------------------------------------- imports
def tabulated_spectrum(omega, s) -> Spectrum:
    """S(w) [m^2 s/rad] interpolated linearly from a table, zero outside it."""
    omega, s = np.asarray(omega, float), np.asarray(s, float)
    if omega.ndim != 1 or omega.shape != s.shape or omega.size < 2:
        raise ValueError("a spectrum table needs two 1-D columns of equal length >= 2")
    if np.any(~np.isfinite(omega)) or np.any(~np.isfinite(s)) or np.any(s < 0):
        raise ValueError("a spectrum table must hold finite frequencies and non-negative densities")
    if np.any(np.diff(omega) <= 0) or omega[0] < 0:
        raise ValueError("spectrum frequencies must be non-negative and strictly increasing")
    return lambda w: np.interp(w, omega, s, left=0.0, right=0.0)


def _read_columns(path: Path, names: list[tuple[str, ...]]):
    """Read a CSV and return the first present column of each alternative tuple."""
    import pandas as pd

    try:
        df = pd.read_csv(path, comment="#", skipinitialspace=True)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as e:
        raise ValueError(f"{path}: cannot read CSV: {e}") from None
    cols = {c.strip().lower(): c for c in df.columns}
    out = []
    for alts in names:
        hit = next((cols[a] for a in alts if a in cols), None)
        if hit is None:
            raise ValueError(f"{path}: missing column, expected one of {', '.join(alts)}; "
                             f"found {', '.join(df.columns)}")
        values = pd.to_numeric(df[hit], errors="coerce").to_numpy(float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(f"{path}: line {bad[0] + 2}: column {hit!r} is not a number")
        out.append((hit.strip().lower(), values))
    return out


def read_spectrum(path: str | Path) -> Spectrum:
    """A user spectrum from CSV: columns ``omega`` [rad/s] and ``S`` [m^2 s/rad], or
    ``f`` [Hz] and ``S_f`` [m^2/Hz] (converted: S(w) = S(f) / 2 pi)."""
    path = Path(path)
    (name, x), (_, s) = _read_columns(path, [("omega", "f", "frequency"), ("s", "s_f", "s_omega")])
    if name == "omega":
        return tabulated_spectrum(x, s)
    return tabulated_spectrum(2.0 * np.pi * x, s / (2.0 * np.pi))


def wave_from_elevation(t, eta, *, direction: float = 0.0, ramp_time: float = 0.0,
                        water_depth: float = float("inf")) -> WaveField:
    """A measured elevation series ``eta`` [m] at times ``t`` [s] (uniform step) as a WaveField.

    The field's t = 0 is the first sample. Its discrete Fourier components
    reproduce the (de-meaned) record exactly at the sample times and repeat it
    with the record's length; the removed mean is kept in ``meta['mean']``.
    """
    t, eta = np.asarray(t, float), np.asarray(eta, float)
    if t.ndim != 1 or t.shape != eta.shape or t.size < 4:
        raise ValueError("an elevation series needs two 1-D arrays of equal length >= 4")
    if np.any(~np.isfinite(eta)) or np.any(~np.isfinite(t)):
        raise ValueError("the elevation series holds NaN or infinite values")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * dt.mean():
        raise ValueError("the elevation series must have a uniform, increasing time step")
    n = t.size
    spec = np.fft.rfft(eta - eta.mean())[1:]
    amp = 2.0 * np.abs(spec) / n
    if n % 2 == 0:
        amp[-1] /= 2.0  # the Nyquist term is not doubled
    omega = 2.0 * np.pi * np.arange(1, spec.size + 1) / (n * dt.mean())
    phase = np.angle(spec)
    hs = 4.0 * np.std(eta)
    return WaveField(omega=omega, amplitude=amp, phase=phase, direction=direction,
                     ramp_time=ramp_time, kind="measured", hs=float(hs),
                     tp=float(2.0 * np.pi / omega[np.argmax(amp)]), water_depth=water_depth,
                     meta={"mean": float(eta.mean()), "repeat_period": float(n * dt.mean())})


def wave_field(spec, water_depth: float = float("inf")) -> WaveField:
    """The WaveField of a :class:`oswec_ros.config.WaveSpec` in ``water_depth`` [m]."""
    if spec.kind == "regular":
        return regular_wave(spec.height, spec.period, direction=spec.direction, ramp_time=spec.ramp_time,
                            water_depth=water_depth)
    return irregular_wave(spec.hs, spec.tp, spectrum=spec.spectrum, gamma=spec.gamma, seed=spec.seed,
                          n_components=spec.n_components, discretisation=spec.discretisation,
                          ramp_time=spec.ramp_time, direction=spec.direction, water_depth=water_depth)


def read_elevation(path: str | Path, **kwargs) -> WaveField:
    """A measured elevation series from CSV (columns ``time`` [s], ``eta`` [m]) as a WaveField."""
    (_, t), (_, eta) = _read_columns(Path(path), [("time", "t"), ("eta", "elevation")])
    return wave_from_elevation(t, eta, **kwargs)
