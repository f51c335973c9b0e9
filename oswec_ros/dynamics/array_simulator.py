"""The N-flap Cummins equation, one step at a time (a per-flap command list) or a whole record.

    (diag(I_h) + A_inf) theta'' + int_0^t K(t - tau) theta'(tau) dtau + diag(C_h) theta
        = M_exc(t) + M_pto(t) - d theta' |theta'|

with theta the N pitches, A_inf and the memory kernels K(t) full N x N matrices (the
couplings between flaps), per-flap excitation (carrying each flap's position) and a PTO
command per flap. The scheme is the single flap's (:mod:`oswec_ros.dynamics`), stepped by
:mod:`oswec_ros.dynamics.array_kernels` (one flap: the single flap's own step); the kernels from
:func:`oswec_ros.dynamics.radiation.array_radiation_kernel`, the excitation from
:func:`oswec_ros.dynamics.excitation.array_excitation_source`, and the outputs are the single
flap's :class:`~oswec_ros.dynamics.outputs.StepOutput`, one per flap.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from ..hydro.coefficients import ArrayHydro
from ..pto import ImpedanceCommand, PtoModel, fixed_command
from ..waves import WaveField
from .array_kernels import (MAX_SWEEPS, NOT_CONVERGED, ArrayMemory, CoupledMatrices, run_array, solve_small,
                            write_rows)
from .checks import check_hydro, check_wave_band
from .excitation import CHUNK, ExcitationSeries, array_excitation_source
from .kernels import MEMORY_BLOCK, OK, P
from .outputs import OUTPUT_FIELDS, FlapMotion, StepOutput
from .radiation import KERNEL_DURATION, ArrayKernel, array_radiation_kernel, check_time_step, convolution_plan
from .simulator import CAUSES, DivergenceError, flap_parameters

ARRAY_CAUSES = {**CAUSES, NOT_CONVERGED: f"the coupled step did not converge in {MAX_SWEEPS} sweeps (command {{cmd}})"}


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
        self._fpar = np.array([flap_parameters(h, dt, d, max_pitch) for h, d in zip(self.flaps, drag)])
        mass = np.array(hydro.added_mass_inf, float)
        mass[np.diag_indices(n)] = self._fpar[:, P.mass]
        self._work = np.empty((10, n))
        kp = (kernel.pitch * kernel.dt).transpose(0, 2, 1)  # [m, j, i]
        ks = (kernel.surge * kernel.dt).transpose(0, 2, 1)
        self._plan = convolution_plan(kp, ks)
        # the single flap's 2 m / dt element by element; M^-1 once (each step's theta'' jump is a product)
        self._coupled = CoupledMatrices(mass, np.linalg.inv(mass), np.ascontiguousarray(hydro.added_mass_surge_inf, float),
                                        2.0 * mass / dt, np.ascontiguousarray(0.5 * kp[0].T),
                                        np.ascontiguousarray(0.5 * ks[0].T))
        self._coupled_args = tuple(self._coupled)  # plain tuples into numba (see oswec_ros.dynamics.kernels)
        self._excitation = array_excitation_source(self.flaps, wave, dt)
        self._chunk_index, self._chunk = -1, None
        self._reset(pitch0, pitch_rate0)

    def _reset(self, pitch0, pitch_rate0):
        n = self.n_flaps
        kd, gr = self._plan[0], self._plan[1]
        length = kd.shape[1] // n + 1
        segments, _, _, bins = gr.shape
        hist = np.zeros((2 * length, n))
        hist[0] = hist[length] = 0.5 * pitch_rate0  # trapezoid end weight of the first sample
        self._memory = tuple(ArrayMemory(
            *self._plan, hist=hist, block=np.zeros((2, MEMORY_BLOCK)), xr=np.zeros((segments, n, bins)),
            xi=np.zeros((segments, n, bins)), yb=np.zeros((bins - 1, 2 * n)), zr=np.empty((2 * n, bins)),
            zi=np.empty((2 * n, bins)), buf=np.empty(2 * (bins - 1), complex)))
        self._ist = np.zeros(3, dtype=np.int64)
        f0, f0s = self._forcing(0)
        rhs = f0 - self._fpar[:, P.stiffness] * pitch0 - self._fpar[:, P.drag] * pitch_rate0 * np.abs(pitch_rate0)
        a0 = np.empty(n)
        solve_small(self._coupled.mass, rhs, a0, np.empty((n, n)), np.empty(n))
        self._st = np.array([pitch0, pitch_rate0, a0, np.zeros(n)])
        self._rows = np.empty((n, len(OUTPUT_FIELDS)))
        zero = np.zeros((n, n))
        write_rows(self._fpar, self._coupled.mass, self._coupled.mass_surge, zero, zero, 0.0, self._st, f0, f0s,
                   np.zeros(n), np.zeros(n), self._rows)  # t = 0: no memory yet, as the single flap
        self.initial_rows = self._rows.copy()
        self._output = self._as_outputs(self._rows, 0)

    def _forcing(self, k: int):
        c, i = divmod(k, CHUNK)
        if c != self._chunk_index:
            self._chunk_index = c
            self._chunk = self._excitation.series(c * CHUNK, CHUNK)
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
        n_ok, status = run_array(self._fpar, self._coupled_args, self._memory, self._st, self._ist, *self._chunk,
                                 k % CHUNK, count, command_arrays, self._work, out)
        if status != OK:
            self._fail(k + n_ok, status, commands)

    def _fail(self, step, status, commands):
        i = int(self._ist[2])
        cause = ARRAY_CAUSES[status].format(cmd=commands[i], max_pitch=self._fpar[i, P.max_pitch])
        raise DivergenceError(step, step * self.dt, f"flap {i + 1}: {cause}")
