"""Wave excitation of the flap on the step grid: from wave components or from a measured elevation.

``M_exc(t) = ramp(t) Re sum_j a_j X(w_j) exp(i (w_j t + phi_j))`` from the wave
components (:class:`oswec_ros.waves.WaveField`), or the convolution of a measured
elevation series with the excitation impulse response
(:func:`excitation_from_elevation`). The simulator reads the excitation in chunks of
:data:`CHUNK` steps from one of the sources :func:`excitation_source` picks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hydro.coefficients import HingeHydro
from ..hydro.irf import excitation_irf
from ..waves import WaveField, ramp
from .kernels import synthesise

CHUNK = 2048  # excitation is synthesised on the step grid in chunks of this many steps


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


class _ComponentExcitation:
    """Excitation from wave components, synthesised chunk by chunk on the step grid."""

    def __init__(self, hydro: HingeHydro, wave: WaveField, dt: float):
        self.wave, self.dt = wave, dt
        carrier = wave.amplitude * np.exp(1j * wave.phase)
        self.phasor = carrier * hydro.excitation_at(wave.omega, wave.direction)
        self.phasor_s = carrier * hydro.excitation_at(wave.omega, wave.direction, surge=True)

    def chunk(self, c: int):
        t0 = c * CHUNK * self.dt
        pitch, surge = np.zeros(CHUNK), np.zeros(CHUNK)
        synthesise(self.wave.omega, self.phasor, self.phasor_s, t0, self.dt, CHUNK, pitch, surge)
        r = ramp(t0 + self.dt * np.arange(CHUNK), self.wave.ramp_time)
        return r * pitch, r * surge


class _SeriesExcitation:
    def __init__(self, series: ExcitationSeries):
        self.series = series

    def chunk(self, c: int):
        s = slice(c * CHUNK, (c + 1) * CHUNK)
        pitch, surge = self.series.pitch[s], self.series.surge[s]
        if pitch.size < CHUNK:  # past the end: NaN makes the step report it
            pad = np.full(CHUNK - pitch.size, np.nan)
            pitch, surge = np.concatenate([pitch, pad]), np.concatenate([surge, pad])
        return pitch, surge


class _StillWater:
    def chunk(self, c: int):
        return np.zeros(CHUNK), np.zeros(CHUNK)


def excitation_source(hydro: HingeHydro, wave: WaveField | ExcitationSeries | None, dt: float):
    """The source whose ``chunk(c)`` gives (pitch [N m], surge [N]) excitation at steps c CHUNK .. (c+1) CHUNK - 1."""
    if wave is None:
        return _StillWater()
    if isinstance(wave, ExcitationSeries):
        if abs(wave.dt - dt) > 1e-12 * dt:
            raise ValueError(f"excitation series step {wave.dt} s differs from the simulation dt {dt} s")
        return _SeriesExcitation(wave)
    if isinstance(wave, WaveField):
        return _ComponentExcitation(hydro, wave, dt)
    raise TypeError(f"wave must be a WaveField, an ExcitationSeries or None, got {type(wave).__name__}")
