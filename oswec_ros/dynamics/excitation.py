"""Wave excitation of the flap on the step grid: from wave components or from a measured elevation.

``M_exc(t) = ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j))`` from the wave
components (:class:`oswec_ros.waves.WaveField`), or the convolution of a measured
elevation series with the excitation impulse response
(:func:`excitation_from_elevation`). The simulator reads the excitation from one of the
sources :func:`excitation_source` picks: a batch run all of it at once, the step API in
chunks of :data:`CHUNK` steps. An array's flaps: :func:`array_excitation_source`, one value per
flap and step.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import fft as sp_fft

from ..hydro.coefficients import HingeHydro
from ..hydro.irf import excitation_irf
from ..waves import WaveField, ramp
from .kernels import synthesise

CHUNK = 2048  # the step API synthesises the excitation in chunks of this many steps


@dataclass(frozen=True)
class ExcitationSeries:
    """Excitation already on the step grid (t_k = k dt): pitch [N m], surge [N], elevation [m]."""

    dt: float
    pitch: np.ndarray
    surge: np.ndarray
    elevation: np.ndarray

    def __post_init__(self):
        if not (self.pitch.shape == self.surge.shape == self.elevation.shape) or self.pitch.ndim != 1:
            raise ValueError("ExcitationSeries arrays must be 1-D and of equal length")


def excitation_from_elevation(hydro: HingeHydro, eta, dt: float, *, direction: float = 0.0,
                              ramp_time: float = 0.0, irf_duration: float = 40.0) -> ExcitationSeries:
    """Excitation from a measured elevation series at the flap, ``eta`` [m] at t_k = k dt [s].

    ``M(t_k) = ramp(t_k) dt sum_m f(m dt) eta(t_k - m dt)`` over |m dt| <= irf_duration
    [s], with the non-causal excitation kernel ``f(t) = (1/pi) int Re{X(w) e^{i w t}} dw``
    (:func:`oswec_ros.hydro.irf.excitation_irf`). The elevation is taken as 0
    outside the record, so the first and last ``irf_duration`` seconds feel its ends.
    """
    eta = np.asarray(eta, float)
    if eta.ndim != 1 or eta.size < 2 or not np.all(np.isfinite(eta)):
        raise ValueError("the elevation series must be a 1-D array of finite values [m]")
    m = int(round(irf_duration / dt))
    tau = dt * np.arange(-m, m + 1)
    r = ramp(dt * np.arange(eta.size), ramp_time)
    out = []
    for surge in (False, True):
        x = hydro.excitation_at(hydro.omega, direction, surge=surge)  # the database's own column
        ke = excitation_irf(hydro.omega, x, tau) * dt
        out.append(r * np.convolve(eta, ke, mode="full")[m:m + eta.size])
    return ExcitationSeries(dt=dt, pitch=out[0], surge=out[1], elevation=r * eta)


def pto_lever_arm(hydro: HingeHydro) -> float:
    """Lever arm of the wave loads above the hinge [m], ``|sum X_pitch conj(X_surge)| / sum |X_surge|^2``.

    The excitation's centre of pressure (least squares over the hydro band), used to
    express the PTO and drag torques as surge forces; NaN without surge data.
    """
    xs = hydro.excitation_surge
    den = np.sum(np.abs(xs) ** 2)
    return float(abs(np.sum(hydro.excitation * np.conj(xs))) / den) if den > 0 else math.nan


def component_sum(omega, phasors, t0: float, dt: float, n: int) -> np.ndarray:
    """``out[s, k] = Re sum_j phasors[s, j] exp(i w_j (t0 + k dt))`` for k = 0 .. n-1 (w [rad/s], t [s]).

    Evenly spaced frequencies (the 'fixed' discretisation) are summed in blocks by a chirp-z
    transform (:func:`_chirp_z_sum`, FFTs: O(n log n) per signal instead of O(n x components));
    other frequency sets, few components or few steps by the compiled rotation
    (:func:`oswec_ros.dynamics.kernels.synthesise`), restarted every :data:`CHUNK` steps.
    Both agree with the direct sum to round-off (about 1e-13 of the signal's amplitude).
    """
    omega = np.ascontiguousarray(omega, dtype=float)
    phasors = np.ascontiguousarray(np.atleast_2d(phasors), dtype=complex)
    out = np.zeros((phasors.shape[0], n))
    if n == 0 or omega.size == 0:
        return out
    plan = _chirp_z_plan(omega, dt, n) if omega.size >= CZT_MIN_COMPONENTS and n >= CZT_MIN_STEPS else None
    if plan is None:
        for k in range(0, n, CHUNK):
            synthesise(omega, phasors, t0 + k * dt, dt, out[:, k:k + CHUNK])
        return out
    return _chirp_z_sum(omega, phasors, t0, dt, n, *plan)


CZT_MIN_COMPONENTS = 32  # below this many components (or steps) the rotation is cheaper
CZT_MIN_STEPS = 64
_UNIFORM_PHASE_TOL = 1e-12  # [rad] phase error allowed over a block by taking the frequencies as evenly spaced
#                             (a few ulps of spread from rounding pass; a genuinely uneven set does not)


def _chirp_z_plan(omega, dt, n):
    """The chirp-z tables (:func:`_chirp_tables`) for evenly spaced ``omega``, else None.

    The FFT length L (a power of two >= 2 x components) is the one with the least FFT work
    for n steps: blocks of L - components + 1 steps, ceil(n / block) FFTs of L.
    """
    j = omega.size
    dw = (omega[-1] - omega[0]) / (j - 1)
    smallest = max(256, 1 << int(math.ceil(math.log2(2 * j))))
    length = min((smallest << i for i in range(3)), key=lambda L: -(-n // (L - j + 1)) * L * math.log2(L))
    spread = np.max(np.abs(omega - (omega[0] + dw * np.arange(j))))
    if not dw > 0 or spread * (length - j + 1) * dt > _UNIFORM_PHASE_TOL:
        return None
    return _chirp_tables(dw * dt, omega[0] * dt, j, length)


@functools.lru_cache(maxsize=32)
def _chirp_tables(theta, w0_dt, j, length):
    """(block, FFT of the chirp filter conj(c_m), c_j for the inputs, the output carrier
    exp(i w_0 b dt) c_b) for W = exp(i theta); shared by the runs of one frequency set."""
    block = length - j + 1
    lag = np.arange(length)
    lag = np.where(lag < block, lag, lag - length)  # circular index -> lag b - j
    b = np.arange(block)
    return (block, sp_fft.fft(np.conj(_chirp(theta, lag))), _chirp(theta, np.arange(j)),
            np.exp(1j * w0_dt * b) * _chirp(theta, b))


def _chirp(theta, m):
    return np.exp(0.5j * theta * np.asarray(m, dtype=float) ** 2)


def _chirp_z_sum(omega, phasors, t0, dt, n, block, filter_fft, chirp_in, carrier):
    """Bluestein's chirp-z transform per block of ``block`` steps starting at tau:
    ``sum_j Q_j W^(j b) = c_b sum_j (Q_j c_j) conj(c_(b-j))`` with ``Q_j = P_j exp(i w_j tau)``,
    ``W = exp(i dw dt)``, ``c_m = W^(m^2 / 2)``; the phase at each block start is exact."""
    j, length = omega.size, filter_fft.size
    n_blocks = -(-n // block)
    tau = t0 + dt * block * np.arange(n_blocks)
    padded = np.zeros((phasors.shape[0], n_blocks, length), dtype=complex)
    padded[:, :, :j] = phasors[:, None, :] * (np.exp(1j * np.outer(tau, omega)) * chirp_in)
    spectrum = sp_fft.fft(padded, axis=-1, overwrite_x=True)
    spectrum *= filter_fft
    conv = sp_fft.ifft(spectrum, axis=-1, overwrite_x=True)[..., :block]
    out = conv.real * carrier.real
    out -= conv.imag * carrier.imag
    return out.reshape(phasors.shape[0], -1)[:, :n]


def elevation_series(wave: WaveField, dt: float, n: int) -> np.ndarray:
    """The elevation [m] of ``wave`` at t_k = k dt, k = 0 .. n-1, ramp included:
    :meth:`oswec_ros.waves.WaveField.elevation` itself for a few components (exact at each
    instant, cheap), else :func:`component_sum` (to round-off, without the O(n x components) cost)."""
    if wave.omega.size < CZT_MIN_COMPONENTS:
        return wave.elevation(dt * np.arange(n))
    total = component_sum(wave.omega, wave.amplitude * np.exp(1j * wave.phase), 0.0, dt, n)[0]
    return ramp(dt * np.arange(n), wave.ramp_time) * total


class _ComponentExcitation:
    """Excitation from wave components, synthesised on the step grid."""

    def __init__(self, hydro: HingeHydro, wave: WaveField, dt: float):
        self.wave, self.dt = wave, dt
        carrier = wave.amplitude * np.exp(1j * wave.phase)
        self.phasors = np.array([carrier * hydro.excitation_at(wave.omega, wave.direction),
                                 carrier * hydro.excitation_at(wave.omega, wave.direction, surge=True)])

    def series(self, k0: int, n: int):
        loads = self._loads(k0, n, self.phasors)
        return loads[0], loads[1]

    def pitch_series(self, k0: int, n: int) -> np.ndarray:
        return self._loads(k0, n, self.phasors[:1])[0]

    def surge_series(self, k0: int, n: int) -> np.ndarray:
        return self._loads(k0, n, self.phasors[1:])[0]

    def _loads(self, k0: int, n: int, phasors) -> np.ndarray:
        t0 = k0 * self.dt
        loads = component_sum(self.wave.omega, phasors, t0, self.dt, n)
        # the ramp is exactly 1 from its end on (cos(pi) = -1): only the steps before it are scaled
        ramped = min(n, max(0, math.ceil((self.wave.ramp_time - t0) / self.dt) + 1))
        if ramped:
            loads[:, :ramped] *= ramp(t0 + self.dt * np.arange(ramped), self.wave.ramp_time)
        return loads


class _SeriesExcitation:
    def __init__(self, series: ExcitationSeries):
        self.data = series

    def series(self, k0: int, n: int):
        s = slice(k0, k0 + n)
        pitch, surge = self.data.pitch[s], self.data.surge[s]
        if pitch.size < n:  # past the end: NaN makes the step report it
            pad = np.full(n - pitch.size, np.nan)
            pitch, surge = np.concatenate([pitch, pad]), np.concatenate([surge, pad])
        return pitch, surge

    def pitch_series(self, k0: int, n: int) -> np.ndarray:
        return self.series(k0, n)[0]

    def surge_series(self, k0: int, n: int) -> np.ndarray:
        return self.series(k0, n)[1]


class _StillWater:
    def series(self, k0: int, n: int):
        return np.zeros(n), np.zeros(n)

    def pitch_series(self, k0: int, n: int) -> np.ndarray:
        return np.zeros(n)

    surge_series = pitch_series


def excitation_source(hydro: HingeHydro, wave: WaveField | ExcitationSeries | None, dt: float):
    """The source whose ``series(k0, n)`` gives (pitch [N m], surge [N]) excitation at steps k0 .. k0 + n - 1
    (``pitch_series`` and ``surge_series``: one of them)."""
    if wave is None:
        return _StillWater()
    if isinstance(wave, ExcitationSeries):
        if abs(wave.dt - dt) > 1e-12 * dt:
            raise ValueError(f"excitation series step {wave.dt} s differs from the simulation dt {dt} s")
        return _SeriesExcitation(wave)
    if isinstance(wave, WaveField):
        return _ComponentExcitation(hydro, wave, dt)
    raise TypeError(f"wave must be a WaveField, an ExcitationSeries or None, got {type(wave).__name__}")


class _ArrayComponentExcitation:
    """Every flap's excitation from one WaveField in one synthesis: the 2N phasor rows (each flap's
    own, as :class:`_ComponentExcitation`'s) through one :func:`component_sum`."""

    def __init__(self, flaps: Sequence[HingeHydro], wave: WaveField, dt: float):
        carrier = wave.amplitude * np.exp(1j * wave.phase)
        self.wave, self.dt, self.n_flaps = wave, dt, len(flaps)
        self.phasors = np.array([carrier * h.excitation_at(wave.omega, wave.direction, surge=surge)
                                 for surge in (False, True) for h in flaps])

    def series(self, k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        t0 = k0 * self.dt
        both = component_sum(self.wave.omega, self.phasors, t0, self.dt, n)
        both *= ramp(t0 + self.dt * np.arange(n), self.wave.ramp_time)
        return np.ascontiguousarray(both[:self.n_flaps].T), np.ascontiguousarray(both[self.n_flaps:].T)


class _StackedExcitation:
    """One source per flap (:func:`excitation_source`), stacked flap by flap."""

    def __init__(self, sources):
        self.sources = sources

    def series(self, k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        parts = [s.series(k0, n) for s in self.sources]
        return (np.ascontiguousarray(np.stack([p for p, _ in parts], axis=1)),
                np.ascontiguousarray(np.stack([q for _, q in parts], axis=1)))


def array_excitation_source(flaps: Sequence[HingeHydro], wave: WaveField | Sequence[ExcitationSeries] | None,
                            dt: float):
    """The source whose ``series(k0, n)`` gives (pitch [N m], surge [N]) excitation (n, N) of the flaps
    ``flaps`` (each flap's :class:`HingeHydro`, its position in its excitation) at steps
    k0 .. k0 + n - 1: from one WaveField at the array's origin, one ExcitationSeries per flap, or
    still water (None)."""
    if isinstance(wave, WaveField):
        return _ArrayComponentExcitation(flaps, wave, dt)
    if wave is not None and len(wave) != len(flaps):
        raise ValueError(f"{len(wave)} excitation series for {len(flaps)} flaps: give one per flap")
    return _StackedExcitation([excitation_source(h, None if wave is None else wave[i], dt)
                               for i, h in enumerate(flaps)])
