"""The twin's stepping policy: when the flaps step, with which PTO commands, and what is a fault (no ROS).

:class:`SteppingPolicy` owns one run's plant, a :class:`oswec_ros.dynamics.plant.Plant` (one flap,
or an array: N coupled flaps, each with its own controller), and a :class:`oswec_ros.run.RunRecord`
per flap. Its inputs are the events the
flap_dynamics node sees: a PTO command for a flap arrived (:meth:`SteppingPolicy.on_command`),
a timer tick (:meth:`SteppingPolicy.on_tick`, with which flaps have a controller connected).
Wall time [s] comes in as an argument, so tests drive it by hand. Each input answers with the
next action: an :class:`Advance` (a step was taken with these commands: publish its outputs) or
``None`` (wait). An array steps when every flap's command for the step is in (lockstep), or on
the tick (realtime); each flap's faults are its own.

Modes
- ``lockstep``: step k -> k+1 as soon as the valid command for step k arrives.
  Without one, a tick applies the ``fallback`` command at once while no
  controller is connected, or once ``command_timeout`` has passed since the last
  state went out.
- ``realtime``: every tick is one step. The command for step k that arrived
  before the tick is used; a missing one is *late* (the last command is held),
  or, once none came for ``command_timeout``, replaced by the fallback. The
  clock starts with the first command (step 0 waits for it, up to
  ``command_timeout``), so the loop's start-up latency is not counted as lateness.
  Step k is due at step 0's tick + k dt: a tick more than half a step before its
  step's time is ignored (a timer's catch-up, queued while the plant was held up).

Fallback ``zero`` is no PTO torque, ``hold`` the last command applied. Commands
with invalid gains are counted as *rejected*, commands for another step as
*stale*; both are ignored. A controller that comes back rejoins at the next step.
The plant applies the PTO machine's limits to every command (``limits``: the torque limit and
the end stop, :class:`oswec_ros.pto.Limits`), as in a headless run.
A second command for a step that already has one means two controllers command the
flap at once: the run ends there, counted *refused* and incomplete, rather than let
them race (:meth:`SteppingPolicy.refuse` ends a run so for any reason).

The policy is also the plant's power meter: :attr:`SteppingPolicy.reading` is the
:class:`oswec_ros.power.PowerReading` of the current state, whatever the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .hydro.coefficients import ArrayHydro
from .array.run import ArrayResult, array_result
from .chain import SimulationResult
from .dynamics import StepOutput
from .dynamics.plant import Plant
from .hydro.coefficients import HingeHydro
from .power import PowerMeter, PowerReading, meter_reading
from .pto import ImpedanceCommand, Limits
from .run import RunRecord, TwinSummary, array_twin_summary
from .waves import WaveField

MODES = ("lockstep", "realtime")
FALLBACKS = ("zero", "hold")
FALLBACK_BURST = 100  # lockstep fallback steps per tick at most, so the executor keeps serving callbacks


@dataclass(frozen=True)
class Advance:
    """One step was taken with ``commands`` (one per flap): publish ``outputs`` (the states at t_{k+1}).

    ``fallback``: the warning to log when a fallback command was applied (None: none was);
    ``last``: this was the run's final step (publish it, then finish).
    """

    commands: tuple[ImpedanceCommand, ...]
    outputs: tuple[StepOutput, ...]
    fallback: str | None = None
    last: bool = False

    @property
    def output(self) -> StepOutput:
        """Flap 1's output (the single flap's)."""
        return self.outputs[0]

    @property
    def command(self) -> ImpedanceCommand:
        """Flap 1's command (the single flap's)."""
        return self.commands[0]


class SteppingPolicy:
    """One twin run's stepping and fault policy; starts at wall time ``now`` [s] at step 0.

    hydro: a :class:`HingeHydro` (one flap) or an :class:`ArrayHydro` (N flaps); wave, dt [s]:
    the simulation; n_steps: run length [-]; mode: 'lockstep' | 'realtime'; command_timeout [s]
    of wall time; fallback: 'zero' | 'hold'; run_id: the run's id; foreign: the node's live count
    of other runs' messages (topic -> n), reported in the summary; limits: the PTO machine's
    (:class:`oswec_ros.pto.Limits`, one or one per flap; the plant applies them); energy_flux
    [W/m] and width [m]: the incident flux and flap width of the power meters' capture figures.
    Flaps are numbered from 0 here (1 in topic names).
    """

    def __init__(self, hydro: HingeHydro | ArrayHydro, wave: WaveField, dt: float, n_steps: int, *, now: float,
                 mode: str = "lockstep", command_timeout: float = 2.0, fallback: str = "zero",
                 run_id: str = "", foreign: dict | None = None, limits: Limits | Sequence[Limits] | None = None,
                 energy_flux: float = math.nan, width: float = math.nan):
        if mode not in MODES:
            raise ValueError(f"stepping mode must be one of {', '.join(MODES)}, got {mode!r}")
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {', '.join(FALLBACKS)}, got {fallback!r}")
        self.array = hydro if isinstance(hydro, ArrayHydro) else None
        self.sim = Plant(hydro, wave, dt, limits=limits)
        self.n_flaps = self.sim.n_flaps
        self.records = [RunRecord(h, wave, dt, mode=mode, run_id=run_id, limits=lim)
                        for h, lim in zip(self.sim.flaps, self.sim.limits)]
        self.record = self.records[0]  # the run's: the stepping faults of a single flap
        for r in self.records if foreign is not None else ():
            r.foreign = foreign  # the node's gate keeps counting into it
        self.flux, self.width = energy_flux, width
        self.meters = [PowerMeter() for _ in range(self.n_flaps)]
        self.readings: list[PowerReading] = [None] * self.n_flaps
        self._append(self.sim.outputs)
        self.n_steps, self.mode = n_steps, mode
        self.command_timeout, self.fallback_kind = command_timeout, fallback
        self.finished = False
        self.last_commands = [ImpedanceCommand()] * self.n_flaps
        self.arrived: dict[int, ImpedanceCommand] = {}  # flap -> its command for the current step
        self.answered = [-1] * self.n_flaps             # the last step a command came for, per flap
        self.waiting_since = now                  # lockstep: when the last states went out [s]
        self.last_heard = [now] * self.n_flaps    # realtime: when a flap's command was last used [s]
        self.tick_times: list[float] = []         # realtime: wall time of each step [s]

    @property
    def outputs(self) -> tuple[StepOutput, ...]:
        """The current state of every flap (at start: step 0, to publish before any command)."""
        return self.sim.outputs

    @property
    def output(self) -> StepOutput:
        """Flap 1's current state (the single flap's)."""
        return self.sim.outputs[0]

    @property
    def reading(self) -> PowerReading:
        """Flap 1's power meter reading (the single flap's)."""
        return self.readings[0]

    def begin(self, now: float) -> tuple[StepOutput, ...]:
        """States 0 go out at wall time ``now`` [s]: the command timeout counts from here, not from
        construction (building the simulator can take seconds on a loaded machine). Returns them."""
        self.sent(now)
        self.last_heard = [now] * self.n_flaps
        return self.sim.outputs

    def sent(self, now: float) -> None:
        """A step's states went out at wall time ``now`` [s]: the command timeout counts from here, so
        the plant's own step (numba compiling it on a first run, a loaded machine) is not the
        controller's lateness."""
        self.waiting_since = now

    @property
    def steps_per_tick(self) -> int:
        """How often the node may call :meth:`on_tick` in a row while it advances."""
        return FALLBACK_BURST if self.mode == "lockstep" else 1

    # ------------------------------------------------------------ inputs
    def on_command(self, step: int, command: ImpedanceCommand | str, now: float, law: str = "unknown",
                   gains: dict | None = None, flap: int = 0) -> Advance | None:
        """A command for ``flap``'s ``step`` arrived at ``now`` [s]: the core command, or why it was
        invalid (str). ``law`` and ``gains`` name the controller's law for the summary.
        """
        if self.finished:
            return None
        k, record = self.sim.step_index, self.records[flap]
        if isinstance(command, str):
            record.count("rejected", f"{self._where(flap)}step {step}: {command}")
            return None
        if step == self.answered[flap]:
            self.refuse(f"a second command for {self._where(flap)}step {step}: two controllers are commanding "
                        "the flap", flap)
            return None
        if step != k:
            record.count("stale", f"{self._where(flap)}command for step {step} while at step {k}")
            return None
        self.answered[flap] = step
        record.pto_name, record.pto_gains = law, dict(gains or {})
        self.arrived[flap] = command
        if self.mode == "lockstep" and len(self.arrived) == self.n_flaps:
            return self._advance(self._take_arrived(), now)
        return None

    def on_tick(self, now: float, controller_connected: bool | Sequence[bool]) -> Advance | None:
        """A timer tick at ``now`` [s]: a fallback step (lockstep), the tick's step (realtime), or None.
        ``controller_connected``: whether a controller is connected, one value or one per flap."""
        if self.finished:
            return None
        connected = ([controller_connected] * self.n_flaps if isinstance(controller_connected, bool)
                     else list(controller_connected))
        if self.mode == "lockstep":
            return self._lockstep_watchdog(now, connected)
        return self._realtime_tick(now)

    # ------------------------------------------------------------ policy
    def _where(self, flap: int) -> str:
        return f"flap {flap + 1} " if self.array is not None else ""

    def _take_arrived(self) -> list:
        commands = [self.arrived.get(i) for i in range(self.n_flaps)]
        self.arrived.clear()
        return commands

    def _lockstep_watchdog(self, now: float, connected: list[bool]) -> Advance | None:
        missing = [i for i in range(self.n_flaps) if i not in self.arrived]
        awaited = [i for i in missing if connected[i]]  # a flap without a controller is not waited for
        if awaited and now - self.waiting_since <= self.command_timeout:
            return None
        commands, warnings = self._take_arrived(), []
        for i in missing:
            why = f"no command within {self.command_timeout} s" if connected[i] else "no controller connected"
            commands[i] = self._fallback(i, f"{self._where(i)}step {self.sim.step_index}: {why}", warnings)
        return self._advance(commands, now, "; ".join(warnings))

    def waits_for_start(self, now: float) -> bool:
        """Realtime: step 0 waits for every flap's first command, up to ``command_timeout``."""
        return self.sim.step_index == 0 and len(self.arrived) < self.n_flaps and \
            all(now - heard < self.command_timeout for heard in self.last_heard)

    def _realtime_tick(self, now: float) -> Advance | None:
        k = self.sim.step_index
        if self.waits_for_start(now):
            return None
        if k > 0 and now < self.tick_times[0] + (k - 0.5) * self.sim.dt:
            return None
        self.tick_times.append(now)
        commands, warnings = self._take_arrived(), []
        for i, command in enumerate(commands):
            if command is not None:
                self.last_heard[i] = now
            elif now - self.last_heard[i] > self.command_timeout:
                commands[i] = self._fallback(i, f"{self._where(i)}step {k}: no command for {self.command_timeout} s",
                                             warnings)
            else:
                self.records[i].count("late", f"{self._where(i)}step {k}: command late, holding the last one")
                commands[i] = self.last_commands[i]
        return self._advance(commands, now, "; ".join(warnings))

    def _fallback(self, flap: int, detail: str, warnings: list) -> ImpedanceCommand:
        """Flap ``flap``'s fallback command, counted; its warning goes into ``warnings``."""
        self.records[flap].count("fallback", detail)
        warnings.append(f"{detail}: applying the {self.fallback_kind} fallback torque")
        return self.last_commands[flap] if self.fallback_kind == "hold" else ImpedanceCommand()

    def refuse(self, reason: str, flap: int = 0) -> None:
        """End the run here, incomplete: it cannot go on honestly (``reason``, counted *refused*)."""
        if not self.finished:
            self.records[flap].count("refused", reason)
            self.finished = True

    @property
    def refused(self) -> list[str]:
        """Why the run was ended early (empty: it was not)."""
        return [why for r in self.records for why in r.fault_examples["refused"]]

    def _append(self, outputs: tuple[StepOutput, ...]) -> None:
        for i, out in enumerate(outputs):
            self.records[i].append(out)  # the final state too: the node publishes every step
            self.readings[i] = meter_reading(self.meters[i], out.t, out.power, flux=self.flux, width=self.width)

    def _advance(self, commands: list, now: float, fallback: str = "") -> Advance:
        commands = tuple(commands)
        outputs = self.sim.step(commands)
        self.last_commands = list(commands)
        self._append(outputs)
        self.waiting_since = now
        self.finished = outputs[0].step >= self.n_steps
        return Advance(commands, outputs, fallback or None, self.finished)

    # ------------------------------------------------------------ the end
    @property
    def steps_done(self) -> int:
        """Steps taken so far [-]."""
        return len(self.record.outputs) - 1

    def outcome(self) -> tuple[SimulationResult | ArrayResult, TwinSummary]:
        """The run's time series and summary, also after an interrupted run (marked incomplete):
        a single flap's SimulationResult, or an array's ArrayResult and its summary per flap."""
        jitter = np.diff(self.tick_times) - self.sim.dt if self.tick_times else None
        for r in self.records:
            r.jitter = jitter
        complete = self.sim.step_index >= self.n_steps and not self.refused
        results = [r.result() for r in self.records]
        summaries = [r.summary(complete, res) for r, res in zip(self.records, results)]
        if self.array is None:
            return results[0], summaries[0]
        return array_result(results, self.array), array_twin_summary(summaries, self.array.positions)
