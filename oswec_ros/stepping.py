"""The twin's stepping policy: when the flap steps, with which PTO command, and what is a fault (no ROS).

:class:`SteppingPolicy` owns one run's :class:`oswec_ros.dynamics.FlapSimulator`
and :class:`oswec_ros.run.RunRecord`. Its inputs are the events the
flap_dynamics node sees: a PTO command arrived (:meth:`SteppingPolicy.on_command`),
a timer tick (:meth:`SteppingPolicy.on_tick`, with whether a controller is
connected). Wall time [s] comes in as an argument, so tests drive it by hand.
Each input answers with the next action: an :class:`Advance` (a step was taken
with this command: publish its output) or ``None`` (wait).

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

Fallback ``zero`` is no PTO torque, ``hold`` the last command applied. Commands
with invalid gains are counted as *rejected*, commands for another step as
*stale*; both are ignored. A controller that comes back rejoins at the next step.
Every command is clipped to the plant's ``torque_limit`` (the PTO machine's, if set).
A second command for a step that already has one means two controllers command the
flap at once: the run ends there, counted *refused* and incomplete, rather than let
them race (:meth:`SteppingPolicy.refuse` ends a run so for any reason).

The policy is also the plant's power meter: :attr:`SteppingPolicy.reading` is the
:class:`oswec_ros.power.PowerReading` of the current state, whatever the controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .chain import SimulationResult
from .dynamics import FlapSimulator, StepOutput
from .hydro.coefficients import HingeHydro
from .power import PowerMeter, PowerReading, meter_reading
from .pto import ImpedanceCommand
from .run import RunRecord, TwinSummary
from .waves import WaveField

MODES = ("lockstep", "realtime")
FALLBACKS = ("zero", "hold")
FALLBACK_BURST = 100  # lockstep fallback steps per tick at most, so the executor keeps serving callbacks


@dataclass(frozen=True)
class Advance:
    """One step was taken with ``command``: publish ``output`` (the state at t_{k+1}).

    ``fallback``: the warning to log when the fallback command was applied (None: it was not);
    ``last``: this was the run's final step (publish it, then finish).
    """

    command: ImpedanceCommand
    output: StepOutput
    fallback: str | None = None
    last: bool = False


class SteppingPolicy:
    """One twin run's stepping and fault policy; starts at wall time ``now`` [s] at step 0.

    hydro, wave, dt [s]: the simulation (:class:`FlapSimulator`); n_steps: run length [-];
    mode: 'lockstep' | 'realtime'; command_timeout [s] of wall time; fallback: 'zero' | 'hold';
    run_id: the run's id; foreign: the node's live count of other runs' messages (topic -> n),
    reported in the summary; torque_limit [N m]: the plant's (inf: none); energy_flux [W/m] and
    width [m]: the incident flux and flap width of the power meter's capture figures.
    """

    def __init__(self, hydro: HingeHydro, wave: WaveField, dt: float, n_steps: int, *, now: float,
                 mode: str = "lockstep", command_timeout: float = 2.0, fallback: str = "zero",
                 run_id: str = "", foreign: dict | None = None, torque_limit: float = math.inf,
                 energy_flux: float = math.nan, width: float = math.nan):
        if mode not in MODES:
            raise ValueError(f"stepping mode must be one of {', '.join(MODES)}, got {mode!r}")
        if fallback not in FALLBACKS:
            raise ValueError(f"fallback must be one of {', '.join(FALLBACKS)}, got {fallback!r}")
        self.sim = FlapSimulator(hydro, wave, dt)
        self.record = RunRecord(hydro, wave, dt, mode=mode, run_id=run_id)
        if foreign is not None:
            self.record.foreign = foreign  # the node's gate keeps counting into it
        self.torque_limit, self.flux, self.width = torque_limit, energy_flux, width
        self.meter = PowerMeter()
        self._append(self.sim.output)
        self.n_steps, self.mode = n_steps, mode
        self.command_timeout, self.fallback_kind = command_timeout, fallback
        self.finished = False
        self.last_command = ImpedanceCommand()
        self.pending: dict[int, ImpedanceCommand] = {}  # realtime: the command waiting for its tick
        self.answered = -1                        # the last step a command came for
        self.waiting_since = now                  # lockstep: when the last state went out [s]
        self.last_heard = now                     # realtime: when a command was last used [s]
        self.tick_times: list[float] = []         # realtime: wall time of each step [s]

    @property
    def output(self) -> StepOutput:
        """The current state (at start: step 0, to publish before any command)."""
        return self.sim.output

    def begin(self, now: float) -> StepOutput:
        """State 0 goes out at wall time ``now`` [s]: the command timeout counts from here, not from
        construction (building the simulator can take seconds on a loaded machine). Returns it."""
        self.waiting_since = self.last_heard = now
        return self.sim.output

    @property
    def steps_per_tick(self) -> int:
        """How often the node may call :meth:`on_tick` in a row while it advances."""
        return FALLBACK_BURST if self.mode == "lockstep" else 1

    # ------------------------------------------------------------ inputs
    def on_command(self, step: int, command: ImpedanceCommand | str, now: float, law: str = "unknown",
                   gains: dict | None = None) -> Advance | None:
        """A command for ``step`` arrived at ``now`` [s]: the core command, or why it was invalid (str).

        ``law`` and ``gains`` name the controller's law for the summary.
        """
        if self.finished:
            return None
        k = self.sim.step_index
        if isinstance(command, str):
            self.record.count("rejected", f"step {step}: {command}")
            return None
        if step == self.answered:
            self.refuse(f"a second command for step {step}: two controllers are commanding the flap")
            return None
        if step != k:
            self.record.count("stale", f"command for step {step} while at step {k}")
            return None
        self.answered = step
        self.record.pto_name, self.record.pto_gains = law, dict(gains or {})
        if self.mode == "lockstep":
            return self._advance(command, now)
        self.pending[k] = command
        return None

    def on_tick(self, now: float, controller_connected: bool) -> Advance | None:
        """A timer tick at ``now`` [s]: a fallback step (lockstep), the tick's step (realtime), or None."""
        if self.finished:
            return None
        if self.mode == "lockstep":
            return self._lockstep_watchdog(now, controller_connected)
        return self._realtime_tick(now)

    # ------------------------------------------------------------ policy
    def _lockstep_watchdog(self, now: float, controller_connected: bool) -> Advance | None:
        if controller_connected and now - self.waiting_since <= self.command_timeout:
            return None
        why = f"no command within {self.command_timeout} s" if controller_connected else \
            "no controller connected"
        return self._fallback(f"step {self.sim.step_index}: {why}", now)

    def _realtime_tick(self, now: float) -> Advance | None:
        k = self.sim.step_index
        if k == 0 and 0 not in self.pending and now - self.last_heard < self.command_timeout:
            return None
        self.tick_times.append(now)
        command = self.pending.pop(k, None)
        self.pending.clear()
        if command is not None:
            self.last_heard = now
            return self._advance(command, now)
        if now - self.last_heard > self.command_timeout:
            return self._fallback(f"step {k}: no command for {self.command_timeout} s", now)
        self.record.count("late", f"step {k}: command late, holding the last one")
        return self._advance(self.last_command, now)

    def _fallback(self, detail: str, now: float) -> Advance:
        self.record.count("fallback", detail)
        command = self.last_command if self.fallback_kind == "hold" else ImpedanceCommand()
        return self._advance(command, now, f"{detail}: applying the {self.fallback_kind} fallback torque")

    def refuse(self, reason: str) -> None:
        """End the run here, incomplete: it cannot go on honestly (``reason``, counted *refused*)."""
        if not self.finished:
            self.record.count("refused", reason)
            self.finished = True

    def _append(self, out: StepOutput) -> None:
        self.record.append(out)  # the final state too: the node publishes every step
        self.reading: PowerReading = meter_reading(self.meter, out.t, out.power, flux=self.flux, width=self.width)

    def _advance(self, command: ImpedanceCommand, now: float, fallback: str | None = None) -> Advance:
        if command.torque_limit > self.torque_limit:
            command = replace(command, torque_limit=self.torque_limit)
        out = self.sim.step(command)
        self.last_command = command
        self._append(out)
        self.waiting_since = now
        self.finished = out.step >= self.n_steps
        return Advance(command, out, fallback, self.finished)

    # ------------------------------------------------------------ the end
    @property
    def steps_done(self) -> int:
        """Steps taken so far [-]."""
        return len(self.record.outputs) - 1

    def outcome(self) -> tuple[SimulationResult, TwinSummary]:
        """The run's time series and summary, also after an interrupted run (marked incomplete)."""
        if self.tick_times:
            self.record.jitter = np.diff(self.tick_times) - self.sim.dt
        result = self.record.result()
        complete = self.sim.step_index >= self.n_steps and not self.record.faults["refused"]
        return result, self.record.summary(complete, result)
