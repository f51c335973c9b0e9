"""Passive built-in controllers: the linear PTO laws.

- ``damper``: ``M = -c theta'`` (the study's c = 12000 N m s/rad);
- ``spring_damper``: ``M = -(c theta' + k theta)``;
- ``optimal_passive``: the damper tuned to the sea state
  (:func:`oswec_ros.frequency.optimal_passive_damping`, 'spectral' by default: the constant
  damping that maximises the linear mean power over the sea's components; Falnes, *Ocean Waves
  and Oscillating Systems*, 2002, sec. 6.2).

All return an :class:`ImpedanceCommand`, applied inside the step without a sample delay, and
the same one every step (:meth:`Controller.fixed_command`): a batch run stays compiled.
"""

from __future__ import annotations

from ..frequency import OPTIMAL_METHODS, optimal_passive_damping
from ..pto import ImpedanceCommand
from .base import Controller


def _damping(name: str, value) -> float:
    if not float(value) >= 0:
        raise ValueError(f"{name}: damping must be >= 0 [N m s/rad], got {value!r}")
    return float(value)


class Damper(Controller):
    """Linear damper ``M = -damping theta'``, damping [N m s/rad] (the device files' ``pto.kind: damper``)."""

    name = "damper"

    def __init__(self, damping: float = 12000.0, **params):
        super().__init__(**params)
        self.damping = _damping(self.name, damping)

    def fixed_command(self) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping)

    def command(self, obs) -> ImpedanceCommand:
        return self.fixed_command()


class SpringDamper(Controller):
    """``M = -(damping theta' + stiffness theta)``: damping [N m s/rad], stiffness [N m/rad]
    (k < 0 cancels part of the restoring torque)."""

    name = "spring_damper"

    def __init__(self, damping: float = 12000.0, stiffness: float = 0.0, **params):
        super().__init__(**params)
        self.damping = _damping(self.name, damping)
        self.stiffness = float(stiffness)
        if not abs(self.stiffness) < float("inf"):
            raise ValueError(f"{self.name}: stiffness must be finite [N m/rad], got {stiffness!r}")

    def fixed_command(self) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping, stiffness=self.stiffness)

    def command(self, obs) -> ImpedanceCommand:
        return self.fixed_command()


class OptimalPassive(Controller):
    """The damper tuned at reset to the plant's sea state; ``method``: 'spectral', 'peak' or 'energy'."""

    name = "optimal_passive"

    def __init__(self, method: str = "spectral", **params):
        super().__init__(**params)
        if method not in OPTIMAL_METHODS:
            raise ValueError(f"{self.name}: method must be 'spectral', 'peak' or 'energy', got {method!r}")
        self.method = method
        self.damping = 0.0

    def reset(self, plant) -> None:
        super().reset(plant)
        self.damping = optimal_passive_damping(plant.hydro, plant.require_sea_state(), self.method)

    def fixed_command(self) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping)

    def command(self, obs) -> ImpedanceCommand:
        return self.fixed_command()
