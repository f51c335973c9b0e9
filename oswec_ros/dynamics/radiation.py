"""Radiation memory of 1..N flaps: the kernels on the step grid, their time-step checks and the models.

``K(t) = (2/pi) int B(w) cos(w t) dw`` sampled at t_m = m dt (:class:`RadiationKernel`; every
K_ij of an array: :class:`ArrayKernel`), applied either as a convolution on the step grid or,
one flap only, as a fitted state-space model (:data:`RADIATION_MODELS`, the ``radiation`` option
of the simulator). :func:`convolution_plan`: the tables of the array's memory
(:func:`oswec_ros.dynamics.array_kernels.memory`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import block_diag

from ..hydro.coefficients import ArrayHydro, HingeHydro
from ..hydro.irf import fine_damping, fit_state_space, radiation_irf
from ..waves import WaveField
from .array_kernels import FFT_BLOCK
from .kernels import (MEMORY_BLOCK, ConvolutionMemory, StateSpaceMemory, block_memory, run_convolution,
                      run_state_space, step_convolution, step_state_space)

HISTORY_ROOM = 4096  # [steps] free room of the convolution history between moves
#: [s] longest radiation kernel. The kernel is cut where it has decayed (``rel_tol``), which this
#: cap must not pre-empt: WEC-Sim's 60 s cut the shipped flaps' kernels while still significant,
#: and their damping at 12 s by 0.2-0.3 % (reactive control then "beat" |F|^2 / (8 B));
#: decayed to 1e-4 of its peak, every shipped flap's kernel ends within 70 s.
KERNEL_DURATION = 120.0
#: R^2 the plant's state-space radiation fit reaches (:func:`oswec_ros.hydro.irf.fit_state_space`): the
#: fit's low-frequency damping follows its R^2 on the kernel (the shipped flap's kernel at 0.999:
#: B off by 4-37 % at 10-12 s; at 0.99999: within 2.2 % from 4 to 12 s)
STATE_SPACE_R2 = 0.99999


@dataclass(frozen=True)
class RadiationKernel:
    """Radiation memory kernels sampled on the step grid, t_m = m dt (m = 0 .. N-1).

    pitch [N m/rad/s... i.e. N m s^-1 rad^-1 per s]: K(t) of the pitch moment;
    surge [N/rad/s per s]: the matching surge-force kernel. Beyond N dt they are 0.
    aliasing_error [-]: :func:`kernel_aliasing_error` of the hydro at dt, computed with the
    kernel (NaN: not known, the simulator computes it), so that runs reusing a kernel do
    not recompute it.
    """

    dt: float
    pitch: np.ndarray
    surge: np.ndarray
    aliasing_error: float = math.nan

    @property
    def duration(self) -> float:
        """Length of the kernel [s]."""
        return self.dt * (self.pitch.size - 1)


def radiation_kernel(hydro: HingeHydro, dt: float, duration: float = KERNEL_DURATION,
                     rel_tol: float = 1e-4) -> RadiationKernel:
    """K(t) for pitch and surge from B(w) (:func:`oswec_ros.hydro.irf.radiation_irf`) on t = 0, dt, ..

    It is cut where both kernels stay below ``rel_tol`` of their peak, at ``duration`` [s] at
    the latest (:data:`KERNEL_DURATION`; WEC-Sim's default convolution time is 60 s).
    """
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
    t = dt * np.arange(int(math.ceil(duration / dt)) + 1)
    kp = radiation_irf(hydro.omega, hydro.radiation_damping, t)
    ks = radiation_irf(hydro.omega, hydro.radiation_damping_surge, t)
    n = max(_significant_length(kp, rel_tol), _significant_length(ks, rel_tol), 2)
    return RadiationKernel(dt=dt, pitch=kp[:n], surge=ks[:n], aliasing_error=kernel_aliasing_error(hydro, dt))


@dataclass(frozen=True)
class ArrayKernel:
    """Radiation kernels of an array on the step grid, ``pitch[m, i, j]`` = K_ij(m dt) [N m/rad/s
    per s] (moment on flap i from the pitch rate of flap j), ``surge[m, i, j]`` the surge force's."""

    dt: float
    pitch: np.ndarray
    surge: np.ndarray

    @property
    def duration(self) -> float:
        return self.dt * (self.pitch.shape[0] - 1)


def array_radiation_kernel(hydro: ArrayHydro, dt: float, duration: float = KERNEL_DURATION,
                           rel_tol: float = 1e-4) -> ArrayKernel:
    """Every K_ij of the array, each computed as the single flap's kernel is
    (:func:`radiation_kernel`), cut where all stay below ``rel_tol`` of their peaks."""
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
    t = dt * np.arange(int(math.ceil(duration / dt)) + 1)
    n = hydro.n_flaps
    kp, ks = np.empty((t.size, n, n)), np.empty((t.size, n, n))
    for i in range(n):
        for j in range(n):
            kp[:, i, j] = radiation_irf(hydro.omega, hydro.radiation_damping[:, i, j], t)
            ks[:, i, j] = radiation_irf(hydro.omega, hydro.radiation_damping_surge[:, i, j], t)
    length = max([_significant_length(k[:, i, j], rel_tol) for k in (kp, ks) for i in range(n) for j in range(n)] + [2])
    return ArrayKernel(dt=dt, pitch=kp[:length], surge=ks[:length])


def _significant_length(k, rel_tol):
    peak = np.max(np.abs(k))
    if peak == 0:
        return 0
    return int(np.flatnonzero(np.abs(k) >= rel_tol * peak)[-1]) + 2


def kernel_aliasing_error(hydro: HingeHydro, dt: float) -> float:
    """Radiation damping folded back by sampling the kernel at ``dt``, max over the band / max B [-].

    The trapezoid-sampled kernel applies ``B(w) + sum_{n != 0} B(|w + 2 pi n / dt|)``
    (Poisson summation), B being the damping the kernel is built from
    (:func:`oswec_ros.hydro.irf.fine_damping`, tail included).
    """
    w_fine, b_fine = fine_damping(hydro.omega, hydro.radiation_damping)
    w, w_s = hydro.omega, 2.0 * math.pi / dt
    folded = np.zeros_like(w)
    for n in range(1, int(math.ceil((w_fine[-1] + w[-1]) / w_s)) + 1):
        for image in (n * w_s - w, n * w_s + w):
            folded += np.interp(image, w_fine, b_fine, right=0.0)
    return float(np.max(folded) / np.max(np.abs(hydro.radiation_damping)))


def check_time_step(hydro: HingeHydro, dt: float, wave: WaveField | None, tolerance: float = 0.02,
                    aliasing_error: float = math.nan) -> None:
    """Raise ValueError if ``dt`` [s] is too coarse for the radiation kernel or for the waves.

    Kernel: :func:`kernel_aliasing_error` (``aliasing_error`` when known) must stay below ``tolerance``.
    Waves: the components carrying 99 % of the variance need >= 10 steps per period.
    """
    err = kernel_aliasing_error(hydro, dt) if math.isnan(aliasing_error) else aliasing_error
    if err > tolerance:
        finer = dt
        while kernel_aliasing_error(hydro, finer) > tolerance and finer > 1e-3:
            finer /= 2
        raise ValueError(f"dt = {dt} s is too coarse for the radiation kernel: sampled at this step it folds "
                         f"back {100 * err:.1f} % of the peak radiation damping into the band "
                         f"(tolerance {100 * tolerance:g} %); dt = {finer:.4g} s passes")
    if wave is None or not np.any(wave.amplitude):
        return
    order = np.argsort(wave.omega)
    var = np.cumsum(wave.amplitude[order] ** 2)
    w99 = wave.omega[order][np.searchsorted(var, 0.99 * var[-1])]
    if w99 * dt > 2 * math.pi / 10:
        raise ValueError(f"dt = {dt} s is too coarse for the waves: components up to {w99:.3g} rad/s "
                         f"carry 99 % of the variance; use dt <= {2 * math.pi / (10 * w99):.3g} s")


class ConvolutionRadiation:
    """The memory integral on the step grid over a contiguous history of past velocities.

    The history keeps the last velocities in time order followed by free room; when the room
    is used up they move to the front (once per :data:`HISTORY_ROOM` steps), and a batch run
    reserves room for all its steps, so the memory sums never wrap. The steps go in blocks of
    :data:`~oswec_ros.dynamics.kernels.MEMORY_BLOCK`: at a block's first step the memories of
    its steps from the velocities before it are summed in one pass (``block``,
    :func:`~oswec_ros.dynamics.kernels.block_memory`), each step adds its block's own velocities.
    The blocks count from t = 0 whatever the runs and steps, so the step API and a batch run
    sum in the same order (the same bits).
    """

    def __init__(self, kernel: RadiationKernel, pitch_rate0: float):
        kp, ks = kernel.pitch * kernel.dt, kernel.surge * kernel.dt
        self.kr = np.ascontiguousarray(kp[:0:-1])  # dt K(m dt), m = N-1 .. 1: meets the history in time order
        self.ksr = np.ascontiguousarray(ks[:0:-1])
        self.k0 = np.array([0.5 * kp[0], 0.5 * ks[0]])  # the implicit end-of-step terms
        self.keep = self.kr.size + MEMORY_BLOCK - 2  # velocities before the newest the sums may read
        self.hist = np.zeros(self.keep + 1 + HISTORY_ROOM)  # zeros: at rest before t = 0
        self.hist[self.keep] = 0.5 * pitch_rate0  # trapezoid end weight of the first sample
        self.start = self.keep  # index of the newest velocity, for ist[1]
        self.block = np.zeros((2, MEMORY_BLOCK))  # summed at step 0, the first of its block
        self._pack()

    def _pack(self) -> None:
        """The kernels' record of the arrays (a plain tuple: see :mod:`oswec_ros.dynamics.kernels`)."""
        self.memory = tuple(ConvolutionMemory(self.kr, self.ksr, self.k0, self.hist, self.block))

    def reserve(self, ist, steps: int) -> None:
        """Room for ``steps`` more velocities after the newest (ist[1]) without a move."""
        pos, keep = int(ist[1]), self.keep
        if self.hist.size - 1 - pos < steps:
            grown = np.zeros(keep + 1 + steps)
            grown[:keep + 1] = self.hist[pos - keep:pos + 1]
            self.hist, ist[1] = grown, keep
            self._pack()

    def advance(self, par, st, ist, f, fs, cmd, out):
        return step_convolution(par, self.memory, st, ist, f, fs, cmd.damping, cmd.stiffness, cmd.torque_offset,
                                cmd.torque_limit, out)

    def run(self, par, st, ist, f, fs, offset, count, command, out, surge=True):
        return run_convolution(par, self.memory, st, ist, f, fs, offset, count, command, out, surge)

    #: a batch run can leave the surge memory out (``run(..., surge=False)``) and sum it afterwards
    defers_surge = True

    def surge_window(self, newest: int, steps: int) -> np.ndarray:
        """A copy of the velocities the surge memory of ``steps`` steps reads, the first step's
        newest velocity being hist[newest]: hist[newest + 1 - (N - 1) : newest + steps]."""
        return self.hist[newest + 1 - self.ksr.size:newest + steps].copy()

    def settle_surge(self, ist) -> None:
        """The surge sums of the current block after a run without them (``surge=False``), so that
        the steps after it have their surge memory again (from the block's first step, as ever)."""
        into_block = int(ist[0]) % MEMORY_BLOCK
        if into_block:  # (else the coming step sums them)
            first = int(ist[1]) - into_block  # the newest velocity at the block's first step
            block_memory(self.ksr, self.hist[first + 1 - self.ksr.size:first + 1], self.block[1])


class StateSpaceRadiation:
    """K(t) ~ C exp(A t) B fitted to the kernels (:func:`oswec_ros.hydro.irf.fit_state_space`),
    pitch and surge block-diagonal, discretised with the trapezoidal (Tustin) rule."""

    def __init__(self, kernel: RadiationKernel, pitch_rate0: float):
        t = kernel.dt * np.arange(kernel.pitch.size)
        self.fits = tuple(fit_state_space(t, k, r2_target=STATE_SPACE_R2) for k in (kernel.pitch, kernel.surge))
        a = block_diag(*(f.A for f in self.fits))
        b = np.concatenate([f.B.ravel() for f in self.fits])
        n_p = self.fits[0].order
        self.cp = np.concatenate([self.fits[0].C.ravel(), np.zeros(b.size - n_p)])
        self.cs = np.concatenate([np.zeros(n_p), self.fits[1].C.ravel()])
        half = 0.5 * kernel.dt * a
        lhs = np.eye(b.size) - half
        self.m1 = np.ascontiguousarray(np.linalg.solve(lhs, np.eye(b.size) + half))
        self.m2 = np.linalg.solve(lhs, 0.5 * kernel.dt * b)
        self.x = np.zeros(b.size)
        self.memory = tuple(StateSpaceMemory(self.m1, self.m2, self.cp, self.cs, self.x))
        self.start = 0

    def reserve(self, ist, steps: int) -> None:
        """Nothing to reserve: the state is a fixed vector."""

    def advance(self, par, st, ist, f, fs, cmd, out):
        return step_state_space(par, self.memory, st, ist, f, fs, cmd.damping, cmd.stiffness, cmd.torque_offset,
                                cmd.torque_limit, out)

    defers_surge = False  # the surge state is part of the one state vector: always advanced

    def run(self, par, st, ist, f, fs, offset, count, command, out, surge=True):
        return run_state_space(par, self.memory, st, ist, f, fs, offset, count, command, out)


RADIATION_MODELS = {"convolution": ConvolutionRadiation, "state_space": StateSpaceRadiation}
"""Radiation models by name: ``model(kernel, pitch_rate0)`` with ``advance`` (one step, an ImpedanceCommand),
``run`` (a batch, the command as (c, k, u0, limit)),
``reserve(ist, steps)`` (before a batch) and ``start`` (the initial ist[1])."""


def memory_matrix(kp: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """The kernels (L, N, N) ``[m, j, i]`` as the (2N, (L-1) N) matrix of :func:`oswec_ros.dynamics.array_kernels.memory`:
    row i (pitch) or N + i (surge), column q N + j for lag m = L - 1 - q of flap j."""
    length, n = kp.shape[0], kp.shape[1]
    lags = np.arange(length - 1, 0, -1)
    both = np.concatenate([kp[lags], ks[lags]], axis=2)  # [q, j, output]
    return np.ascontiguousarray(both.reshape((length - 1) * n, 2 * n).T)


def convolution_plan(kp: np.ndarray, ks: np.ndarray, block: int = FFT_BLOCK) -> tuple[np.ndarray, ...]:
    """The array memory's constant tables ``(kd, gr, gi, rev, twiddle)``
    (:func:`oswec_ros.dynamics.array_kernels.memory`) from the kernels (L, N, N) ``[m, j, i]`` =
    dt K_ij(m dt) of pitch and surge.

    kd: :func:`memory_matrix` (one flap: its rows are the single flap's reversed kernels). With B
    the block (a power of two <= L), segment d = 1 .. D of the lags (d-1) B + 1 .. (d+1) B - 1
    (those < L) meets the block d blocks back: its 2B-point spectrum / 2B, bins 0 .. B, is
    (gr + i gi)[d-1, o, j] for output o (pitch 0..N-1, surge N..2N-1) from flap j; rev and
    twiddle are the 2B-point FFT's tables."""
    length, n = kp.shape[0], kp.shape[1]
    both = np.concatenate([kp, ks], axis=2)  # [m, j, o]
    b = min(block, 1 << int(math.log2(length)))
    segments = (length - 2) // b + 1
    seg = np.zeros((segments, 2 * b, n, 2 * n))
    for d in range(segments):
        lags = both[d * b + 1:min(d * b + 2 * b, length)]
        seg[d, :lags.shape[0]] = lags
    spectrum = (np.fft.rfft(seg, axis=1) / (2 * b)).transpose(0, 3, 2, 1)
    bits = int(math.log2(2 * b))
    rev = np.array([int(format(i, f"0{bits}b")[::-1], 2) for i in range(2 * b)], dtype=np.int64)
    twiddle = np.exp(-2j * np.pi * np.arange(b) / (2 * b))
    return (memory_matrix(kp, ks), np.ascontiguousarray(spectrum.real), np.ascontiguousarray(spectrum.imag), rev,
            twiddle)
