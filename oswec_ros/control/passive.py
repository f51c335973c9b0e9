"""Passive built-in controllers: the laws of :mod:`oswec_ros.pto` under the controller API.

- ``passive_damper``: ``M = -c theta'`` (the study's c = 12000 N m s/rad);
- ``spring_damper``: ``M = -(c theta' + k theta)``;
- ``optimal_passive``: the damper tuned to the sea state (:func:`oswec_ros.pto.optimal_passive_damping`,
  'spectral' by default: the constant damping that maximises the linear mean power over the
  sea's components; Falnes, *Ocean Waves and Oscillating Systems*, 2002, sec. 6.2).

All return an :class:`ImpedanceCommand`, applied inside the step without a sample delay.
"""

from __future__ import annotations

from ..pto import ImpedanceCommand, optimal_passive_damping
from .base import Controller


class PassiveDamper(Controller):
    """Linear damper ``M = -damping theta'``, damping [N m s/rad]."""

    name = "passive_damper"

    def __init__(self, damping: float = 12000.0, **params):
        super().__init__(**params)
        if not damping >= 0:
            raise ValueError(f"passive_damper: damping must be >= 0 [N m s/rad], got {damping!r}")
        self.damping = float(damping)

    def command(self, obs) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping)


class SpringDamper(Controller):
    """``M = -(damping theta' + stiffness theta)``: damping [N m s/rad], stiffness [N m/rad]."""

    name = "spring_damper"

    def __init__(self, damping: float = 12000.0, stiffness: float = 0.0, **params):
        super().__init__(**params)
        if not damping >= 0:
            raise ValueError(f"spring_damper: damping must be >= 0 [N m s/rad], got {damping!r}")
        self.damping, self.stiffness = float(damping), float(stiffness)

    def command(self, obs) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping, stiffness=self.stiffness)


class OptimalPassive(Controller):
    """The damper tuned at reset to the plant's sea state; ``method``: 'spectral', 'peak' or 'energy'."""

    name = "optimal_passive"

    def __init__(self, method: str = "spectral", **params):
        super().__init__(**params)
        if method not in ("spectral", "peak", "energy"):
            raise ValueError(f"optimal_passive: method must be 'spectral', 'peak' or 'energy', got {method!r}")
        self.method = method
        self.damping = 0.0

    def reset(self, plant) -> None:
        super().reset(plant)
        self.damping = optimal_passive_damping(plant.hydro, plant.require_sea_state(), self.method)

    def command(self, obs) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping)
