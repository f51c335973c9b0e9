"""Latching and declutching: discrete phase control of the flap (Budal & Falnes).

Latching (Budal & Falnes, 1980; Babarit, Duclos & Clement, "Comparison of latching
control strategies for a heaving wave energy device in random sea", Appl. Ocean Res.
26, 2004): when the pitch rate crosses zero the flap is held, and released after a
fixed time so that its next half swing (about half a natural period T_n) ends with the
wave's half period. The timing rule is Budal and Falnes' for a wave of period T:

    T_latch = max(0, (T - T_n) / 2)

with T the sea's peak period Tp (its period for a regular wave), i.e. the rule is
tuned to the sea state, not wave by wave. Between latches the PTO is a damper.

Declutching (Babarit, Guglielmi & Clement, "Declutching control of a wave energy
converter", Ocean Eng. 36, 2009): at the zero crossing the PTO is *unloaded* (free
motion) for ``duration`` seconds, then the damper is engaged again.

The latch is a stiff, critically damped spring about the pitch at the crossing
(natural period 4 dt against I_h + A_inf), applied inside the step as an
:class:`ImpedanceCommand`; the plant's torque limit applies to it too.
"""

from __future__ import annotations

import math

from ..frequency import optimal_passive_damping
from ..pto import ImpedanceCommand
from .base import Controller

LATCH_PERIOD_STEPS = 4  # natural period of the latch spring, in steps


class Latching(Controller):
    """Latch (``mode='latch'``) or declutch (``mode='declutch'``) at each zero of the pitch rate.

    damping [N m s/rad] of the PTO while engaged (default: the sea's optimal passive damping);
    duration [s] of the latch / the free motion (latching default: Budal and Falnes' rule above;
    declutching needs it).
    """

    name = "latching"

    def __init__(self, mode: str = "latch", damping: float | None = None, duration: float | None = None,
                 **params):
        super().__init__(**params)
        if mode not in ("latch", "declutch"):
            raise ValueError(f"latching: mode must be 'latch' or 'declutch', got {mode!r}")
        if mode == "declutch" and duration is None:
            raise ValueError("latching: mode 'declutch' needs duration [s]")
        if duration is not None and not float(duration) >= 0:
            raise ValueError(f"latching: duration must be >= 0 [s], got {duration!r}")
        self.mode, self.damping, self.duration = mode, damping, duration
        self._held_until = -math.inf
        self._held_pitch = 0.0
        self._last_rate = 0.0

    def reset(self, plant) -> None:
        super().reset(plant)
        if self.damping is None:
            self.damping = optimal_passive_damping(plant.hydro, plant.require_sea_state())
        if self.duration is None:
            self.duration = max(0.0, (plant.require_sea_state().tp - plant.natural_period) / 2.0)
        self.damping, self.duration = float(self.damping), float(self.duration)
        inertia = plant.inertia
        self.latch_stiffness = (2.0 * math.pi / (LATCH_PERIOD_STEPS * plant.dt)) ** 2 * inertia
        self.latch_damping = 2.0 * math.sqrt(self.latch_stiffness * inertia)
        self._held_until, self._last_rate = -math.inf, 0.0

    def command(self, obs) -> ImpedanceCommand:
        holding = obs.time < self._held_until - 1e-9
        if not holding and self._last_rate * obs.pitch_rate < 0.0 and self.duration > 0:
            self._held_until, self._held_pitch, holding = obs.time + self.duration, obs.pitch, True
            self._last_rate = 0.0  # the next crossing is counted from the release on
        if not holding:
            self._last_rate = obs.pitch_rate
        if holding and self.mode == "latch":
            ks = self.latch_stiffness
            return ImpedanceCommand(damping=self.latch_damping, stiffness=ks, torque_offset=ks * self._held_pitch)
        if holding:
            return ImpedanceCommand()  # declutched: free motion
        return ImpedanceCommand(damping=self.damping)
