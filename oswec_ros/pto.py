"""The power take-off machine at the hinge: the command it takes each step and its limits (no ROS).

A PTO law is a controller (:mod:`oswec_ros.control`: the built-in laws and a user's own, one
registry). Each step it sends the machine an *impedance command*, :class:`ImpedanceCommand`;
inside the step the plant applies the torque on the flap

    M_pto(t) = clip(-(c theta'(t) + k theta(t)) + u0, -limit, +limit)   [N m]

at every integrator stage, so linear laws act without a sample delay; a nonlinear law sends
``c = k = 0`` and its torque as ``u0`` (held over the step).

The machine's :class:`Limits` belong to the plant, not to a controller: whatever the controller
commands, :class:`oswec_ros.dynamics.plant.Plant` saturates the torque at ``torque_limit`` and,
beyond ``stroke_limit``, engages the :class:`EndStop`. That is the one place they are applied
(headless, twin, score, AEP); the scorecard counts the steps a controller took past them.

Sign convention: torques act ON the flap, pitch theta is positive when the flap top moves
towards +x; absorbed power is ``P = -M_pto theta'`` (see :mod:`oswec_ros.power`), so a damper
``c > 0`` absorbs ``c theta'^2 > 0``.

:class:`PtoModel` is what the plant runs each step: ``command(flap_state, sea_state)`` and
``fixed_command(sea_state)`` (the command when it does not depend on the flap state, else None;
with a fixed command a batch run stays in compiled code). A controller is run as one by
:class:`oswec_ros.control.ControllerPto`; a bare :class:`ImpedanceCommand` is one too (held
for the whole run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

if TYPE_CHECKING:
    from .hydro.coefficients import HingeHydro
    from .waves import WaveField


@dataclass(frozen=True, slots=True)
class ImpedanceCommand:
    """Impedance command for one step.

    damping : c [N m s/rad]; stiffness : k [N m/rad]; torque_offset : u0 [N m];
    torque_limit : saturation of the total PTO torque [N m], ``inf`` for none.
    """

    damping: float = 0.0
    stiffness: float = 0.0
    torque_offset: float = 0.0
    torque_limit: float = math.inf

    def __post_init__(self):
        for name in ("damping", "stiffness", "torque_offset"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"ImpedanceCommand.{name} must be a finite number, got {getattr(self, name)!r}")
        if not self.torque_limit > 0:  # also rejects NaN
            raise ValueError(f"ImpedanceCommand.torque_limit must be > 0 [N m] (inf for none), got {self.torque_limit!r}")

    def torque(self, pitch: float, pitch_rate: float) -> float:
        """PTO torque on the flap [N m] at ``pitch`` [rad], ``pitch_rate`` [rad/s]."""
        m = -(self.damping * pitch_rate + self.stiffness * pitch) + self.torque_offset
        return min(max(m, -self.torque_limit), self.torque_limit)


@runtime_checkable
class PtoModel(Protocol):
    """What the plant runs each step: a controller under :class:`oswec_ros.control.ControllerPto`."""

    name: str

    @property
    def gains(self) -> dict[str, float]: ...

    def command(self, flap_state: Any, sea_state: WaveField | None = None) -> ImpedanceCommand: ...

    def fixed_command(self, sea_state: WaveField | None = None) -> ImpedanceCommand | None: ...


def fixed_command(model, sea_state=None) -> ImpedanceCommand | None:
    """The state-independent command of ``model`` (an ImpedanceCommand is its own), else None."""
    if isinstance(model, ImpedanceCommand):
        return model
    method = getattr(model, "fixed_command", None)
    return None if method is None else method(sea_state)


def command_of(model, flap_state, sea_state=None) -> ImpedanceCommand:
    """``model``'s command for the step from ``flap_state`` (an ImpedanceCommand: itself)."""
    return model if isinstance(model, ImpedanceCommand) else model.command(flap_state, sea_state)


# ------------------------------------------------------------------- limits
STOP_PERIOD = 1.0  # [s] natural period of the end stop against the flap's inertia I_h + A_inf


@dataclass(frozen=True)
class Limits:
    """The PTO machine's limits, the plant's: torque_limit [N m] (the torque saturates there),
    stroke_limit [rad] (an :class:`EndStop` acts beyond it). ``inf``: none."""

    torque_limit: float = math.inf
    stroke_limit: float = math.inf

    def __post_init__(self):
        for name in ("torque_limit", "stroke_limit"):
            if not getattr(self, name) > 0:
                raise ValueError(f"limits.{name} must be > 0 (inf for none), got {getattr(self, name)!r}")
        if math.isfinite(self.stroke_limit) and not self.stroke_limit < math.pi / 2:
            raise ValueError(f"limits.stroke_limit must be < pi/2 [rad] (the flap lies flat there), "
                             f"got {self.stroke_limit!r}")

    @classmethod
    def of_pto(cls, pto) -> "Limits":
        """The limits of a :class:`oswec_ros.config.PtoConfig` (its None: no limit)."""
        return cls(torque_limit=pto.torque_limit or math.inf, stroke_limit=pto.stroke_limit or math.inf)

    def overridden(self, torque_limit: float | None = None, stroke_limit: float | None = None) -> "Limits":
        """These limits with a run's overrides: None keeps this one, 0 is none (a value [N m], [rad])."""
        def value(given, own):
            return own if given is None else (given or math.inf)

        return Limits(torque_limit=value(torque_limit, self.torque_limit),
                      stroke_limit=value(stroke_limit, self.stroke_limit))

    @property
    def gains(self) -> dict[str, float]:
        """The finite limits, for a run summary."""
        return {k: v for k, v in (("torque_limit", self.torque_limit), ("stroke_limit", self.stroke_limit))
                if math.isfinite(v)}


@dataclass(frozen=True)
class EndStop:
    """The end stop at ``|theta| = stroke`` [rad], acting through the PTO machine.

    While ``|theta| > stroke`` at the start of a step, the command gets a stop spring
    ``stiffness`` [N m/rad] about the limit and ``damping`` [N m s/rad]. The decision is taken
    once per step, so the flap can overshoot the stroke by about ``theta' dt``; the torque
    limit limits the stop too. :meth:`of_flap` sizes it: a spring with a natural period of
    :data:`STOP_PERIOD` against I_h + A_inf, critically damped.
    """

    stroke: float
    stiffness: float
    damping: float = 0.0

    @classmethod
    def of_flap(cls, hydro: HingeHydro, stroke: float) -> "EndStop":
        inertia = hydro.inertia_hinge + hydro.added_mass_inf
        ks = (2.0 * math.pi / STOP_PERIOD) ** 2 * inertia
        return cls(float(stroke), ks, 2.0 * math.sqrt(ks * inertia))

    def apply(self, cmd: ImpedanceCommand, pitch: float) -> ImpedanceCommand:
        if abs(pitch) <= self.stroke:
            return cmd
        ks = self.stiffness
        return replace(cmd, damping=cmd.damping + self.damping, stiffness=cmd.stiffness + ks,
                       torque_offset=cmd.torque_offset + ks * math.copysign(self.stroke, pitch))
