"""The flap simulator: the Cummins equation stepped in time, one step at a time or a whole record.

:class:`FlapSimulator` holds the state and drives the compiled step
(:mod:`oswec_ros.dynamics.kernels`) with a radiation model
(:mod:`oswec_ros.dynamics.radiation`) and an excitation source
(:mod:`oswec_ros.dynamics.excitation`); each step returns a :class:`StepOutput`
(columns :data:`OUTPUT_FIELDS` in a batch run, :mod:`oswec_ros.dynamics.outputs`).
:func:`flap_parameters` and :data:`CAUSES` serve the array's simulator too.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from scipy.signal import fftconvolve

from ..hydro.coefficients import HingeHydro
from ..pto import ImpedanceCommand, PtoModel, fixed_command
from ..waves import WaveField
from .checks import check_hydro, check_wave_band
from .excitation import CHUNK, ExcitationSeries, excitation_source, pto_lever_arm
from .kernels import BAD_EXCITATION, BLOW_UP, NON_FINITE, OK, SINGULAR, FlapParameters, P, write_row
from .outputs import COLUMN, OUTPUT_FIELDS, FlapMotion, StepOutput
from .radiation import KERNEL_DURATION, RADIATION_MODELS, RadiationKernel, check_time_step, radiation_kernel


class DivergenceError(RuntimeError):
    """The state became non-finite or blew up; says at which step and why."""

    def __init__(self, step: int, t: float, cause: str):
        super().__init__(f"simulation diverged at step {step} (t = {t:.6g} s): {cause}")
        self.step, self.t, self.cause = step, t, cause


CAUSES = {
    BAD_EXCITATION: "the excitation is not finite (NaN/inf in the wave data, or past the end of an "
                    "excitation series)",
    SINGULAR: "the step equation is singular: the PTO command's stiffness/damping cancel the "
              "flap's inertia (command {cmd})",
    NON_FINITE: "the state became NaN or infinite (command {cmd})",
    BLOW_UP: "|pitch| exceeded max_pitch = {max_pitch:.3g} rad (unstable PTO command {cmd}, or a "
             "wave far outside linear theory)",
}


def flap_parameters(hydro: HingeHydro, dt: float, drag: float, max_pitch: float) -> np.ndarray:
    """The compiled step's :class:`~oswec_ros.dynamics.kernels.FlapParameters` of one flap, as its
    float array: dt [s], drag [N m s^2/rad^2], max_pitch [rad]."""
    lever = pto_lever_arm(hydro)
    return np.array(FlapParameters(
        dt=dt, mass=hydro.inertia_hinge + hydro.added_mass_inf, inertia=hydro.inertia_hinge,
        stiffness=hydro.hydrostatic_stiffness, added_mass_surge_inf=hydro.added_mass_surge_inf, drag=drag,
        inv_lever=1.0 / lever if lever > 0 else 0.0, top=hydro.flap_top_z - hydro.hinge_z, max_pitch=max_pitch),
        dtype=float)


def command_gains(cmd: ImpedanceCommand) -> tuple[float, float, float, float]:
    """The compiled step's PTO command (c, k, u0, limit) of an :class:`ImpedanceCommand`."""
    return cmd.damping, cmd.stiffness, cmd.torque_offset, cmd.torque_limit


DEFERRED_SURGE_FIELDS = ("force_surge_excitation", "force_surge_radiation", "force_surge_total")
"""The columns a batch run without the surge memory (``FlapSimulator.run(surge=False)``) leaves NaN."""
_SURGE_EXC, _SURGE_RAD, _SURGE_TOTAL = (getattr(COLUMN, n) for n in DEFERRED_SURGE_FIELDS)


class DeferredSurge:
    """The surge columns of a batch run made without the surge memory, summed when needed.

    ``rows``: the run's rows; ``window``: the velocities the steps' surge memories read, in time
    order (:meth:`ConvolutionRadiation.surge_window`); ``ksr``: dt K_s(m dt), m = N-1 .. 1;
    ``k0s``: the implicit dt K_s(0) / 2; the surge excitation from ``excitation`` at steps
    ``k``, ``k`` + 1, ... The memory of every step is one FFT correlation (scipy), equal to
    the step loop's sum to round-off. The last row is filled at once (the simulator's state).
    """

    def __init__(self, rows: np.ndarray, window: np.ndarray, ksr: np.ndarray, k0s: float, excitation, k: int):
        self.rows, self.window, self.ksr, self.k0s, self.excitation, self.k = rows, window, ksr, k0s, excitation, k
        last = rows.shape[0] - 1
        rows[:last, [_SURGE_EXC, _SURGE_RAD, _SURGE_TOTAL]] = np.nan
        self._fill(last, np.array([self.ksr @ window[-self.ksr.size:]]))
        self.done = last == 0

    def fill(self) -> None:
        """Write the surge columns of every row (once)."""
        if not self.done:
            self._fill(0, fftconvolve(self.window[:-1], self.ksr[::-1], mode="valid"))
            self.done = True

    def _fill(self, start: int, older: np.ndarray) -> None:
        """The rows from ``start`` on, one per value of ``older``: their memories but for their
        own velocity's term."""
        rows = self.rows[start:start + older.size]
        rows[:, _SURGE_EXC] = self.excitation.surge_series(self.k + start, rows.shape[0])
        rows[:, _SURGE_RAD] = -(self.k0s * rows[:, COLUMN.pitch_rate] + older)
        total = rows[:, _SURGE_EXC].copy()
        for column in range(_SURGE_EXC + 1, _SURGE_TOTAL):  # the terms in write_row's order: the same bits
            total += rows[:, column]
        rows[:, _SURGE_TOTAL] = total


class FlapSimulator:
    """The flap's Cummins equation, one step at a time or a whole record.

    Parameters
    ----------
    hydro : HingeHydro            coefficients about the hinge (checked with :func:`check_hydro`)
    wave : WaveField | ExcitationSeries | None
        the sea at the flap (None: still water, e.g. a free decay)
    dt : float [s]                fixed time step
    pitch0, pitch_rate0 : initial pitch [rad] and pitch rate [rad/s]
    drag : float [N m s^2/rad^2]  quadratic viscous drag coefficient d (0 = off, as in the study)
    kernel : RadiationKernel      precomputed kernel to reuse across runs (must match dt)
    kernel_duration : float [s]   cap of the kernel length when it is computed here
    radiation : str               'convolution' (default: the kernel on the step grid) or
                                  'state_space' (a Hankel-SVD fit of the kernel, trapezoidal in time)
    max_pitch : float [rad]       blow-up threshold (pi/2: the flap lies flat)
    water_depth : float [m]       checked against the hydro's depth (default: the wave's)

    ``step(cmd)`` advances t_k -> t_{k+1} with the PTO command for step k and
    returns the :class:`StepOutput` at t_{k+1}; ``state`` is the current
    :class:`FlapMotion`; ``output`` the last StepOutput (at t = 0: the initial
    state before any PTO command). ``run(pto_model, n_steps)`` is the batch form.
    """

    deferred_surge: DeferredSurge | None = None  # of the last run(surge=False)

    def __init__(self, hydro: HingeHydro, wave: WaveField | ExcitationSeries | None = None, dt: float = 0.1,
                 *, pitch0: float = 0.0, pitch_rate0: float = 0.0, drag: float = 0.0,
                 kernel: RadiationKernel | None = None, kernel_duration: float = KERNEL_DURATION,
                 max_pitch: float = math.pi / 2, water_depth: float | None = None,
                 radiation: str = "convolution"):
        if radiation not in RADIATION_MODELS:
            raise ValueError(f"unknown radiation model {radiation!r}; known: {', '.join(RADIATION_MODELS)}")
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"time step dt must be > 0 [s], got {dt!r}")
        if not (drag >= 0 and math.isfinite(drag)):
            raise ValueError(f"drag coefficient must be >= 0 [N m s^2/rad^2], got {drag!r}")
        if not (math.isfinite(pitch0) and math.isfinite(pitch_rate0)) or abs(pitch0) > max_pitch:
            raise ValueError(f"initial state must be finite with |pitch0| <= {max_pitch} rad, "
                             f"got pitch0 = {pitch0!r}, pitch_rate0 = {pitch_rate0!r}")
        depth = water_depth if water_depth is not None else getattr(wave, "water_depth", None)
        check_hydro(hydro, depth)
        if kernel is None:
            kernel = radiation_kernel(hydro, dt, kernel_duration)
        elif abs(kernel.dt - dt) > 1e-12 * dt:
            raise ValueError(f"radiation kernel was sampled at dt = {kernel.dt} s, the simulation uses {dt} s")
        if isinstance(wave, WaveField):
            check_wave_band(hydro, wave)
        check_time_step(hydro, dt, wave if isinstance(wave, WaveField) else None,
                        aliasing_error=kernel.aliasing_error)
        self.hydro, self.wave, self.dt, self.kernel = hydro, wave, float(dt), kernel
        self._par = flap_parameters(hydro, dt, drag, max_pitch)
        self._radiation_model = RADIATION_MODELS[radiation]
        self._excitation = excitation_source(hydro, wave, dt)
        self._chunk_index, self._chunk = -1, None
        self._reset(pitch0, pitch_rate0)

    # -- state
    def _reset(self, pitch0, pitch_rate0):
        self.radiation = self._radiation_model(self.kernel, pitch_rate0)
        self._ist = np.array([0, self.radiation.start], dtype=np.int64)
        f0, f0s = (float(x[0]) for x in self._excitation.series(0, 1))
        m = self._par[P.mass]
        a0 = (f0 - self._par[P.stiffness] * pitch0 - self._par[P.drag] * pitch_rate0 * abs(pitch_rate0)) / m
        self._st = np.array([pitch0, pitch_rate0, a0, 0.0])
        self._row = np.empty(len(OUTPUT_FIELDS))
        write_row(self._par, 0.0, pitch0, pitch_rate0, a0, f0, 0.0, f0s, 0.0, 0.0, self._row)
        self.initial_row = self._row.copy()
        self._output = self._as_output(self._row, 0)

    def _forcing(self, k: int):
        """Excitation at step k for the step API, from a cached chunk of :data:`CHUNK` steps."""
        c, i = divmod(k, CHUNK)
        if c != self._chunk_index:  # (lists of floats: a step reads two without numpy's indexing)
            self._chunk_index, self._chunk = c, tuple(x.tolist() for x in self._excitation.series(c * CHUNK, CHUNK))
        return self._chunk[0][i], self._chunk[1][i]

    @staticmethod
    def _as_output(row, step) -> StepOutput:
        vals = row.tolist()
        return StepOutput(vals[0], step, *vals[1:])

    @property
    def step_index(self) -> int:
        """Index k of the current state (t = k dt)."""
        return int(self._ist[0])

    @property
    def state(self) -> FlapMotion:
        st = self._st
        k = int(self._ist[0])
        return FlapMotion(k * self.dt, k, float(st[0]), float(st[1]), float(st[2]))

    @property
    def output(self) -> StepOutput:
        return self._output

    # -- stepping
    def step(self, cmd: ImpedanceCommand) -> StepOutput:
        """Advance one step with ``cmd`` (the PTO command for the current step) -> StepOutput at t_{k+1}."""
        if not isinstance(cmd, ImpedanceCommand):
            raise TypeError(f"step() needs a ImpedanceCommand, got {type(cmd).__name__}")
        k = int(self._ist[0])
        f, fs = self._forcing(k + 1)
        status = self.radiation.advance(self._par, self._st, self._ist, f, fs, cmd, self._row)
        if status != OK:
            self._fail(k + 1, status, cmd)
        self._output = self._as_output(self._row, k + 1)
        return self._output

    def run(self, pto_model: PtoModel, n_steps: int, sea_state: WaveField | None = None,
            progress: Callable[[int], None] | None = None, out: np.ndarray | None = None,
            surge: bool = True) -> np.ndarray:
        """Advance ``n_steps`` steps under ``pto_model``; rows (n_steps, len(OUTPUT_FIELDS)).

        A law with a fixed command runs in compiled code, its excitation synthesised
        once for the whole run; any other law is asked for a command every step,
        exactly as the step API would be. ``sea_state`` (default: the simulated wave)
        is passed to the law; ``progress(n_done)`` is called after each :data:`CHUNK`
        steps; ``out`` (optional, shape (n_steps, len(OUTPUT_FIELDS))) receives the rows.

        ``surge`` False (a caller that may not need the surge forces): where the run is compiled
        with the convolution memory, the surge excitation and memory are left out of the loop
        (the surge does not act on the pitch), the columns :data:`DEFERRED_SURGE_FIELDS` are NaN
        but in the last row, and :attr:`deferred_surge` fills them on demand (a
        :class:`DeferredSurge`; None when the rows are complete). The pitch and every other
        column are the same to round-off.
        """
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        sea_state = self.wave if sea_state is None and isinstance(self.wave, WaveField) else sea_state
        cmd = fixed_command(pto_model, sea_state)
        rows = np.empty((n_steps, len(OUTPUT_FIELDS))) if out is None else out
        if rows.shape != (n_steps, len(OUTPUT_FIELDS)):
            raise ValueError(f"out must have shape {(n_steps, len(OUTPUT_FIELDS))}, got {rows.shape}")
        self.deferred_surge = None
        if cmd is None:
            self._run_in_chunks(n_steps, progress, lambda done, count: self._run_stateful(
                pto_model, sea_state, count, rows[done:done + count]))
        elif n_steps:
            self._run_compiled(cmd, n_steps, rows, progress, surge or not self.radiation.defers_surge)
        if n_steps:
            self._row[:] = rows[-1]
            self._output = self._as_output(self._row, int(self._ist[0]))
        return rows

    def _run_compiled(self, cmd, n_steps, rows, progress, surge: bool):
        k = int(self._ist[0]) + 1  # index of the first end-of-step excitation needed
        f, fs = self._excitation.series(k, n_steps) if surge else (self._excitation.pitch_series(k, n_steps),) * 2
        self.radiation.reserve(self._ist, n_steps)  # (the history does not move during the run)
        newest = int(self._ist[1])
        gains = command_gains(cmd)

        def chunk(done, count):
            n_ok, status = self.radiation.run(self._par, self._st, self._ist, f, fs, done, count, gains,
                                              rows[done:done + count], surge)
            if status != OK:
                self._fail(k + done + n_ok, status, cmd)

        try:
            self._run_in_chunks(n_steps, progress, chunk)
        finally:  # (a failed run too: the steps a caller may take after it need their surge sums)
            if not surge:
                self.radiation.settle_surge(self._ist)
        if not surge:
            self.deferred_surge = DeferredSurge(rows, self.radiation.surge_window(newest, n_steps),
                                                self.radiation.ksr, self.radiation.k0[1], self._excitation, k)

    @staticmethod
    def _run_in_chunks(n_steps, progress, run_chunk):
        for done in range(0, n_steps, CHUNK):
            count = min(CHUNK, n_steps - done)
            run_chunk(done, count)
            if progress is not None:
                progress(done + count)

    def _run_stateful(self, pto_model, sea_state, count, rows):
        for i in range(count):
            self.step(pto_model.command(self.state, sea_state))
            rows[i] = self._row

    def _fail(self, step, status, cmd):
        cause = CAUSES[status].format(cmd=cmd, max_pitch=self._par[P.max_pitch])
        raise DivergenceError(step, step * self.dt, cause)
