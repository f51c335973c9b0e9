"""The plant: 1..N flaps under the PTO machine's limits, stepped in time (no ROS).

:class:`Plant` is what every run steps: the headless chain (:mod:`oswec_ros.chain`), the twin's
flap_dynamics node (:mod:`oswec_ros.stepping`), the scorecard and the AEP. One flap runs on
:class:`~oswec_ros.dynamics.simulator.FlapSimulator` (the single-flap kernel: the fast path), N
coupled flaps on :class:`~oswec_ros.dynamics.array_simulator.ArraySimulator` (an array of one
flap too: its kernel takes the single flap's step, the same numbers); either way the plant takes one
command or PTO law per flap and outputs one :class:`StepOutput` per flap (rows ``(steps, N,
fields)``). It applies each flap's :class:`oswec_ros.pto.Limits` here and nowhere else, whatever
the controller: the torque saturates at ``torque_limit`` and the :class:`oswec_ros.pto.EndStop`
acts beyond ``stroke_limit``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable, Sequence

import numpy as np

from ..hydro.coefficients import HingeHydro
from ..pto import EndStop, ImpedanceCommand, Limits, command_of, fixed_command
from .array_simulator import ArraySimulator
from .outputs import OUTPUT_FIELDS, FlapMotion, StepOutput
from .simulator import FlapSimulator


class _Limited:
    """A PTO law (or a bare command) under one flap's limits: the plant's view of it."""

    def __init__(self, law, limits: Limits, stop: EndStop | None):
        self.law, self.limits, self.stop = law, limits, stop
        self.name = getattr(law, "name", "command")

    @property
    def gains(self) -> dict[str, float]:
        return dict(getattr(self.law, "gains", {}))

    def limit(self, cmd: ImpedanceCommand, pitch: float) -> ImpedanceCommand:
        if self.stop is not None:
            cmd = self.stop.apply(cmd, pitch)
        if cmd.torque_limit > self.limits.torque_limit:
            cmd = replace(cmd, torque_limit=self.limits.torque_limit)
        return cmd

    def fixed_command(self, sea_state=None) -> ImpedanceCommand | None:
        if self.stop is not None:  # the end stop depends on the pitch: asked every step
            return None
        cmd = fixed_command(self.law, sea_state)
        return None if cmd is None else self.limit(cmd, 0.0)

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        return self.limit(command_of(self.law, flap_state, sea_state), flap_state.pitch)


def _per_flap(limits, n: int) -> tuple[Limits, ...]:
    limits = Limits() if limits is None else limits
    out = (limits,) * n if isinstance(limits, Limits) else tuple(limits)
    if len(out) != n:
        raise ValueError(f"{len(out)} sets of limits for {n} flaps: give one, or one per flap")
    return out


class Plant:
    """1..N flaps in ``wave`` stepped at ``dt`` [s] under the machine's ``limits``.

    hydro: a :class:`HingeHydro` (one flap) or an :class:`~oswec_ros.hydro.coefficients.ArrayHydro`
    (N coupled flaps); wave: a WaveField, None (still water) or excitation series; limits: one
    :class:`Limits` for every flap or one per flap; drag [N m s^2/rad^2], radiation ('convolution'
    or, one flap only, 'state_space'), kernel, pitch0 [rad], pitch_rate0 [rad/s], water_depth [m],
    max_pitch [rad]: as :class:`FlapSimulator`.

    ``step(commands)`` advances t_k -> t_{k+1} with one command per flap -> one StepOutput per
    flap; ``run(laws, n_steps)`` is the batch form (one PTO law or command per flap) -> rows
    (n_steps, N, len(OUTPUT_FIELDS)).
    """

    def __init__(self, hydro, wave=None, dt: float = 0.1, *, limits: Limits | Sequence[Limits] | None = None,
                 drag=0.0, radiation: str = "convolution", kernel=None, pitch0=0.0, pitch_rate0=0.0,
                 water_depth: float | None = None, max_pitch: float = math.pi / 2):
        options = dict(pitch0=pitch0, pitch_rate0=pitch_rate0, drag=drag, kernel=kernel, water_depth=water_depth,
                       max_pitch=max_pitch)
        if isinstance(hydro, HingeHydro):
            self.sim = FlapSimulator(hydro, wave, dt, radiation=radiation, **options)
            self.flaps = (hydro,)
        else:
            if radiation != "convolution":
                raise ValueError(f"radiation {radiation!r}: an array's plant has the convolution memory only")
            self.sim = ArraySimulator(hydro, wave, dt, **options)
            self.flaps = tuple(self.sim.flaps)
        self.hydro, self.wave, self.dt, self.n_flaps = hydro, wave, float(dt), len(self.flaps)
        self.single = isinstance(self.sim, FlapSimulator)
        self.limits = _per_flap(limits, self.n_flaps)
        self.stops = tuple(EndStop.of_flap(h, lim.stroke_limit) if math.isfinite(lim.stroke_limit) else None
                           for h, lim in zip(self.flaps, self.limits))

    def limited(self, laws) -> list[_Limited]:
        """Each flap's law (or command) under its limits."""
        if len(laws) != self.n_flaps:
            raise ValueError(f"{len(laws)} PTO laws for {self.n_flaps} flaps: give one per flap")
        return [_Limited(law, lim, stop) for law, lim, stop in zip(laws, self.limits, self.stops)]

    # -- state
    @property
    def kernel(self):
        return self.sim.kernel

    @property
    def step_index(self) -> int:
        return self.sim.step_index

    @property
    def outputs(self) -> tuple[StepOutput, ...]:
        """Every flap's current StepOutput (at t = 0: the initial state)."""
        return (self.sim.output,) if self.single else self.sim.output

    @property
    def state(self) -> tuple[FlapMotion, ...]:
        return (self.sim.state,) if self.single else self.sim.state

    @property
    def initial_rows(self) -> np.ndarray:
        """The t = 0 rows (N, len(OUTPUT_FIELDS))."""
        return self.sim.initial_row[None] if self.single else self.sim.initial_rows

    @property
    def deferred_surge(self):
        """The single flap's :class:`~oswec_ros.dynamics.simulator.DeferredSurge` of the last run, else None."""
        return self.sim.deferred_surge if self.single else None

    # -- stepping
    def step(self, commands: Sequence[ImpedanceCommand]) -> tuple[StepOutput, ...]:
        """One step with one command per flap (the machine's limits applied) -> one StepOutput per flap."""
        laws = self.limited(commands)
        cmds = [law.limit(cmd, s.pitch) for law, cmd, s in zip(laws, commands, self.state)]
        return (self.sim.step(cmds[0]),) if self.single else self.sim.step(cmds)

    def run(self, laws, n_steps: int, *, sea_state=None, out: np.ndarray | None = None, surge: bool = True,
            progress: Callable[[int], None] | None = None) -> np.ndarray:
        """``n_steps`` steps under one PTO law (or command) per flap -> rows (n_steps, N, len(OUTPUT_FIELDS)).

        ``out``: room for the rows; ``surge`` False: a single flap's batch run may leave the surge
        memory for :attr:`deferred_surge` (see :meth:`FlapSimulator.run`); ``progress(n_done)``."""
        limited = self.limited(laws)
        shape = (n_steps, self.n_flaps, len(OUTPUT_FIELDS))
        rows = np.empty(shape) if out is None else out
        if rows.shape != shape:
            raise ValueError(f"out must have shape {shape}, got {rows.shape}")
        if self.single:
            self.sim.run(limited[0], n_steps, sea_state=sea_state, progress=progress, out=rows[:, 0, :], surge=surge)
        else:
            rows[:] = self.sim.run(limited, n_steps, sea_state=sea_state, progress=progress)
        return rows
