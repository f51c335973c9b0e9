"""The N-flap Cummins equation, one step at a time (a per-flap command list) or a whole record.

    (diag(I_h) + A_inf) theta'' + int_0^t K(t - tau) theta'(tau) dtau + diag(C_h) theta
        = M_exc(t) + M_pto(t) - d theta' |theta'|

with theta the N pitches, A_inf and the memory kernels K(t) full N x N matrices (the
couplings between flaps), per-flap excitation (carrying each flap's position) and a PTO
command per flap. The scheme is the single flap's (:mod:`oswec_ros.dynamics`), stepped by
:mod:`oswec_ros.array.kernels`; excitation comes from each flap's own source
(:func:`oswec_ros.dynamics.excitation.excitation_source` on :meth:`ArrayHydro.flap`), and
the outputs are the single flap's :class:`~oswec_ros.dynamics.StepOutput`, one per flap.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..dynamics import OUTPUT_FIELDS, DivergenceError, ExcitationSeries, FlapMotion, StepOutput
from ..dynamics.checks import check_hydro, check_wave_band
from ..dynamics.excitation import CHUNK, component_sum, excitation_source, pto_lever_arm
from ..dynamics.kernels import OK
from ..dynamics.radiation import KERNEL_DURATION, _significant_length, check_time_step
from ..dynamics.simulator import _CAUSES
from ..hydro.irf import radiation_irf
from ..pto import ImpedanceCommand, PtoModel, fixed_command
from ..waves import WaveField, ramp
from .coefficients import ArrayHydro
from .kernels import MAX_SWEEPS, NOT_CONVERGED, run_array, solve_small, write_rows

_ARRAY_CAUSES = {**_CAUSES, NOT_CONVERGED: f"the coupled step did not converge in {MAX_SWEEPS} sweeps (command {{cmd}})"}


@dataclass(frozen=True)
class ArrayKernel:
    """Radiation kernels of the array on the step grid, ``pitch[m, i, j]`` = K_ij(m dt) [N m/rad/s
    per s] (moment on flap i from the pitch rate of flap j), ``surge[m, i, j]`` the surge force's."""

    dt: float
    pitch: np.ndarray
    surge: np.ndarray

    @property
    def duration(self) -> float:
        return self.dt * (self.pitch.shape[0] - 1)


def array_radiation_kernel(hydro: ArrayHydro, dt: float, duration: float = KERNEL_DURATION, rel_tol: float = 1e-4) -> ArrayKernel:
    """Every K_ij of the array, each computed as the single flap's kernel is
    (:func:`oswec_ros.dynamics.radiation_kernel`), cut where all stay below ``rel_tol`` of their peaks."""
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


MEMORY_BLOCK = 64  # steps per block of the N-flap memory (oswec_ros.array.kernels.memory): the least work near 600 lags


def memory_matrix(kp: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """The kernels (L, N, N) ``[m, j, i]`` as the (2N, (L-1) N) matrix of :func:`oswec_ros.array.kernels.memory`:
    row i (pitch) or N + i (surge), column q N + j for lag m = L - 1 - q of flap j."""
    length, n = kp.shape[0], kp.shape[1]
    lags = np.arange(length - 1, 0, -1)
    both = np.concatenate([kp[lags], ks[lags]], axis=2)  # [q, j, output]
    return np.ascontiguousarray(both.reshape((length - 1) * n, 2 * n).T)


def convolution_plan(kp: np.ndarray, ks: np.ndarray, block: int = MEMORY_BLOCK) -> tuple[np.ndarray, ...]:
    """The memory's constant tables ``(kd, gr, gi, rev, twiddle)`` (:func:`oswec_ros.array.kernels.memory`)
    from the kernels (L, N, N) ``[m, j, i]`` = dt K_ij(m dt) of pitch and surge.

    kd: :func:`memory_matrix`. With B the block (a power of two <= L), segment d = 1 .. D of the
    lags (d-1) B + 1 .. (d+1) B - 1 (those < L) meets the block d blocks back: its 2B-point
    spectrum / 2B, bins 0 .. B, is (gr + i gi)[d-1, o, j] for output o (pitch 0..N-1, surge
    N..2N-1) from flap j; rev and twiddle are the 2B-point FFT's tables."""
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


class _WaveExcitation:
    """Every flap's excitation from one WaveField in one synthesis: the 2N phasor rows of
    :func:`oswec_ros.dynamics.excitation.excitation_source` (each flap's own) through one
    :func:`component_sum` (one chirp-z pass for the array; row by row the single flap's numbers)."""

    def __init__(self, flaps, wave: WaveField, dt: float):
        carrier = wave.amplitude * np.exp(1j * wave.phase)
        self.wave, self.dt, self.n_flaps = wave, dt, len(flaps)
        self.phasors = np.array([carrier * h.excitation_at(wave.omega, wave.direction, surge=surge)
                                 for surge in (False, True) for h in flaps])

    def series(self, k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(pitch [N m], surge [N]) at steps k0 .. k0 + n - 1, each (n, N) C-contiguous."""
        t0 = k0 * self.dt
        both = component_sum(self.wave.omega, self.phasors, t0, self.dt, n)
        both *= ramp(t0 + self.dt * np.arange(n), self.wave.ramp_time)
        return np.ascontiguousarray(both[:self.n_flaps].T), np.ascontiguousarray(both[self.n_flaps:].T)


def _stacked_series(sources, k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(pitch, surge) (n, N) from one excitation source per flap."""
    parts = [s.series(k0, n) for s in sources]
    return (np.ascontiguousarray(np.stack([p for p, _ in parts], axis=1)),
            np.ascontiguousarray(np.stack([q for _, q in parts], axis=1)))


def _per_flap(value, n: int, name: str) -> np.ndarray:
    out = np.broadcast_to(np.asarray(value, float), (n,)).copy() if np.ndim(value) == 0 else np.asarray(value, float)
    if out.shape != (n,):
        raise ValueError(f"{name} needs one value per flap ({n}), got {np.shape(value)}")
    return out


class ArraySimulator:
    """N coupled flaps stepped in time; the array twin's plant.

    hydro : ArrayHydro; wave : WaveField (the sea at the array's origin), None (still water)
    or one ExcitationSeries per flap; dt [s]; pitch0 [rad], pitch_rate0 [rad/s], drag
    [N m s^2/rad^2]: a value or one per flap; kernel : ArrayKernel to reuse (same dt);
    kernel_duration [s]; max_pitch [rad]; water_depth [m] (checked against the hydro's).

    ``step(commands)`` advances t_k -> t_{k+1} with one :class:`ImpedanceCommand` per flap and
    returns one :class:`StepOutput` per flap at t_{k+1}; ``state`` gives one FlapMotion per flap.
    ``run(pto_models, n_steps)`` is the batch form, rows (n_steps, N, len(OUTPUT_FIELDS)).
    """

    def __init__(self, hydro: ArrayHydro, wave: WaveField | Sequence[ExcitationSeries] | None = None,
                 dt: float = 0.1, *, pitch0=0.0, pitch_rate0=0.0, drag=0.0, kernel: ArrayKernel | None = None,
                 kernel_duration: float = KERNEL_DURATION, max_pitch: float = math.pi / 2, water_depth: float | None = None):
        n = hydro.n_flaps
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
        pitch0, pitch_rate0 = _per_flap(pitch0, n, "pitch0"), _per_flap(pitch_rate0, n, "pitch_rate0")
        drag = _per_flap(drag, n, "drag")
        if not np.all((drag >= 0) & np.isfinite(drag)):
            raise ValueError(f"drag coefficients must be >= 0 [N m s^2/rad^2], got {drag.tolist()}")
        if not (np.all(np.isfinite(pitch0)) and np.all(np.isfinite(pitch_rate0))) or np.any(np.abs(pitch0) > max_pitch):
            raise ValueError(f"initial state must be finite with |pitch0| <= {max_pitch} rad")
        self.flaps = [hydro.flap(i) for i in range(n)]
        depth = water_depth if water_depth is not None else getattr(wave, "water_depth", None)
        for h in self.flaps:
            check_hydro(h, depth)
        if kernel is None:
            kernel = array_radiation_kernel(hydro, dt, kernel_duration)
        elif abs(kernel.dt - dt) > 1e-12 * dt or kernel.pitch.shape[1:] != (n, n):
            raise ValueError(f"radiation kernel (dt {kernel.dt} s, {kernel.pitch.shape[1]} flaps) does not match "
                             f"the simulation (dt {dt} s, {n} flaps)")
        if isinstance(wave, WaveField):
            check_wave_band(self.flaps[0], wave)
        for h in self.flaps:
            check_time_step(h, dt, wave if isinstance(wave, WaveField) else None)
        self.hydro, self.wave, self.dt, self.kernel, self.n_flaps = hydro, wave, float(dt), kernel, n
        self._fpar = np.array([self._flap_parameters(h, d, dt, max_pitch) for h, d in zip(self.flaps, drag)])
        self._mass = np.array(hydro.added_mass_inf, float)
        self._mass[np.diag_indices(n)] = self._fpar[:, 1]
        self._work = np.empty((10, n))
        kp = (kernel.pitch * kernel.dt).transpose(0, 2, 1)  # [m, j, i]
        ks = (kernel.surge * kernel.dt).transpose(0, 2, 1)
        self._conv = convolution_plan(kp, ks)
        # the single flap's 2 m / dt element by element; M^-1 once (each step's theta'' jump is a product)
        self._coupled = (self._mass, np.linalg.inv(self._mass), np.ascontiguousarray(hydro.added_mass_surge_inf, float),
                         2.0 * self._mass / dt, np.ascontiguousarray(0.5 * kp[0].T), np.ascontiguousarray(0.5 * ks[0].T))
        if isinstance(wave, WaveField):
            self._excitation = _WaveExcitation(self.flaps, wave, dt).series
        else:
            sources = [excitation_source(h, self._wave_of(wave, i), dt) for i, h in enumerate(self.flaps)]
            self._excitation = functools.partial(_stacked_series, sources)
        self._chunk_index, self._chunk = -1, None
        self._reset(pitch0, pitch_rate0)

    @staticmethod
    def _flap_parameters(h, drag, dt, max_pitch):
        """The single flap's parameter vector (:mod:`oswec_ros.dynamics.kernels` P_*) of one flap."""
        lever = pto_lever_arm(h)
        return [dt, h.inertia_hinge + h.added_mass_inf, h.inertia_hinge, h.hydrostatic_stiffness,
                h.added_mass_surge_inf, drag, 1.0 / lever if lever > 0 else 0.0, h.flap_top_z - h.hinge_z, max_pitch]

    def _wave_of(self, wave, i):
        if wave is None or isinstance(wave, WaveField):
            return wave
        if len(wave) != self.n_flaps:
            raise ValueError(f"{len(wave)} excitation series for {self.n_flaps} flaps: give one per flap")
        return wave[i]

    def _reset(self, pitch0, pitch_rate0):
        n = self.n_flaps
        length = self._conv[0].shape[1] // n + 1
        self._hist = np.zeros((2 * length, n))
        segments, _, _, bins = self._conv[1].shape
        self._fdl = (np.zeros((segments, n, bins)), np.zeros((segments, n, bins)), np.zeros((bins - 1, 2 * n)),
                     np.empty((2 * n, bins)), np.empty((2 * n, bins)), np.empty(2 * (bins - 1), complex))
        self._hist[0] = self._hist[length] = 0.5 * pitch_rate0  # trapezoid end weight of the first sample
        self._ist = np.zeros(3, dtype=np.int64)
        f0, f0s = self._forcing(0)
        rhs = f0 - self._fpar[:, 3] * pitch0 - self._fpar[:, 5] * pitch_rate0 * np.abs(pitch_rate0)
        a0 = np.empty(n)
        solve_small(self._mass, rhs, a0, np.empty((n, n)), np.empty(n))
        self._st = np.array([pitch0, pitch_rate0, a0, np.zeros(n)])
        self._rows = np.empty((n, len(OUTPUT_FIELDS)))
        zero = np.zeros((n, n))
        write_rows(self._fpar, self._mass, self._coupled[2], zero, zero, 0.0, self._st, f0, f0s, np.zeros(n),
                   np.zeros(n), self._rows)  # t = 0: no memory yet, as the single flap
        self.initial_rows = self._rows.copy()
        self._output = self._as_outputs(self._rows, 0)

    def _forcing(self, k: int):
        c, i = divmod(k, CHUNK)
        if c != self._chunk_index:
            self._chunk_index = c
            self._chunk = self._excitation(c * CHUNK, CHUNK)
        return self._chunk[0][i], self._chunk[1][i]

    @staticmethod
    def _as_outputs(rows, step) -> tuple[StepOutput, ...]:
        return tuple(StepOutput(r[0], step, *r[1:]) for r in rows.tolist())

    @property
    def step_index(self) -> int:
        return int(self._ist[0])

    @property
    def state(self) -> tuple[FlapMotion, ...]:
        k = int(self._ist[0])
        return tuple(FlapMotion(k * self.dt, k, float(th), float(v), float(a))
                     for th, v, a in zip(self._st[0], self._st[1], self._st[2]))

    @property
    def output(self) -> tuple[StepOutput, ...]:
        return self._output

    def _commands(self, commands) -> tuple[np.ndarray, ...]:
        if len(commands) != self.n_flaps:
            raise ValueError(f"{len(commands)} PTO commands for {self.n_flaps} flaps: give one per flap")
        for cmd in commands:
            if not isinstance(cmd, ImpedanceCommand):
                raise TypeError(f"step() needs an ImpedanceCommand per flap, got {type(cmd).__name__}")
        return tuple(np.array([getattr(c, name) for c in commands], float)
                     for name in ("damping", "stiffness", "torque_offset", "torque_limit"))

    def step(self, commands: Sequence[ImpedanceCommand]) -> tuple[StepOutput, ...]:
        """Advance one step with one command per flap -> one StepOutput per flap at t_{k+1}."""
        k = int(self._ist[0])
        self._advance(self._commands(commands), 1, self._rows[None], commands)
        self._output = self._as_outputs(self._rows, k + 1)
        return self._output

    def run(self, pto_models: Sequence[PtoModel], n_steps: int, sea_state: WaveField | None = None,
            progress: Callable[[int], None] | None = None) -> np.ndarray:
        """Advance ``n_steps`` under one PTO law per flap (each its own instance) -> rows (n_steps, N, fields).

        Fixed commands run in compiled code chunk by chunk; otherwise every law is asked every
        step with its flap's state. ``progress(n_done)`` after each chunk."""
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        if len(pto_models) != self.n_flaps:
            raise ValueError(f"{len(pto_models)} PTO laws for {self.n_flaps} flaps: give one per flap")
        sea_state = self.wave if sea_state is None and isinstance(self.wave, WaveField) else sea_state
        fixed = [fixed_command(m, sea_state) for m in pto_models]
        rows = np.empty((n_steps, self.n_flaps, len(OUTPUT_FIELDS)))
        done = 0
        while done < n_steps:
            count = min(n_steps - done, CHUNK - (int(self._ist[0]) + 1) % CHUNK)
            if any(cmd is None for cmd in fixed):
                for i in range(count):
                    self.step([m.command(s, sea_state) for m, s in zip(pto_models, self.state)])
                    rows[done + i] = self._rows
            else:
                self._advance(self._commands(fixed), count, rows[done:done + count], fixed)
            done += count
            if progress is not None:
                progress(done)
        if n_steps:
            self._rows[:] = rows[-1]
            self._output = self._as_outputs(self._rows, int(self._ist[0]))
        return rows

    def _advance(self, command_arrays, count: int, out: np.ndarray, commands) -> None:
        """``count`` steps (within one excitation chunk) with fixed commands, rows into ``out``
        (count, N, fields): the compiled loop shared by step() and run()."""
        k = int(self._ist[0]) + 1
        self._forcing(k)
        n_ok, status = run_array(self._fpar, self._coupled, self._conv, self._fdl, self._hist, self._st, self._ist,
                                 *self._chunk, k % CHUNK, count, *command_arrays, self._work, out)
        if status != OK:
            self._fail(k + n_ok, status, commands)

    def _fail(self, step, status, commands):
        i = int(self._ist[2])
        cause = _ARRAY_CAUSES[status].format(cmd=commands[i], max_pitch=self._fpar[i, 8])
        raise DivergenceError(step, step * self.dt, f"flap {i + 1}: {cause}")
