"""The controller API: what a user's PTO controller receives and returns (no ROS).

Every PTO law is a controller, the built-in ones (:mod:`oswec_ros.control.registry`) as much as
a user's.

A controller subclasses :class:`Controller` and implements ``command(obs)``:
once per time step it receives an :class:`Observation` and returns the PTO
torque on the flap [N m] (a float, held over the step) or a richer
:class:`oswec_ros.pto.ImpedanceCommand` (damping, stiffness, offset: applied by
the simulator inside the step, without a sample delay). Before the first step
``reset(plant)`` receives a :class:`PlantDescription`. See docs/control.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from ..pto import ImpedanceCommand, Limits

if TYPE_CHECKING:
    from ..hydro.coefficients import HingeHydro
    from ..hydro.irf import StateSpace
    from ..waves import WaveField


@dataclass(frozen=True, slots=True)
class Observation:
    """What the controller sees at the start of step ``step`` (time ``time`` = step dt).

    time [s], step [-], pitch [rad], pitch_rate [rad/s], pitch_acc [rad/s^2];
    elevation: surface elevation at the flap [m]; elevation_upwave: at the
    plant's ``upwave_points`` [m] (NaN when the sea is not a wave field).
    """

    time: float
    step: int
    pitch: float
    pitch_rate: float
    pitch_acc: float
    elevation: float = math.nan
    elevation_upwave: tuple[float, ...] = ()


@dataclass(frozen=True)
class PlantDescription:
    """What a controller may know of the plant before the first step.

    dt [s]: control step; hydro: the :class:`HingeHydro` (coefficients about the hinge);
    inertia [kg m^2] = I_h + A_inf; stiffness [N m/rad] = C_h; natural_period [s];
    excitation_omega [rad/s] and excitation_rao [N m/m] (complex, e^{+iwt}, head seas);
    limits: the plant's :class:`oswec_ros.pto.Limits` (the plant applies them whatever the
    controller commands); sea_state: the :class:`WaveField` forecast for the run (spectrum,
    Hs, Tp) or None; upwave_points [m]: distances up-wave of the flap where the elevation is
    observed; radiation: the state-space fit of the plant's radiation kernel
    (:class:`StateSpace`, ``K(t) ~ C e^{At} B``), fitted on first use (a fit costs ~0.1 s).
    """

    dt: float
    hydro: HingeHydro
    inertia: float
    stiffness: float
    natural_period: float
    excitation_omega: np.ndarray
    excitation_rao: np.ndarray
    limits: Limits = field(default_factory=Limits)
    sea_state: WaveField | None = None
    upwave_points: tuple[float, ...] = ()

    @cached_property
    def radiation(self) -> StateSpace:
        from ..dynamics.radiation import radiation_kernel
        from ..hydro.irf import fit_state_space
        kernel = radiation_kernel(self.hydro, self.dt)
        return fit_state_space(self.dt * np.arange(kernel.pitch.size), kernel.pitch, dt=self.dt)

    @property
    def peak_frequency(self) -> float:
        """The sea state's peak frequency 2 pi / Tp [rad/s] (ValueError without a sea state)."""
        return 2.0 * math.pi / self.require_sea_state().tp

    def require_sea_state(self) -> WaveField:
        if self.sea_state is None:
            raise ValueError("this controller is tuned to the sea state: the plant description has none")
        return self.sea_state


class Controller:
    """Base class of a PTO controller; subclass it and implement :meth:`command`.

    ``__init__(**params)`` keeps the parameters (from YAML or ``--controller-param
    k=v``) in ``self.params``; a subclass takes its own as keyword arguments and
    passes the rest on, so an unknown parameter is a TypeError naming it.
    ``name`` defaults to the class name in snake case.
    """

    name: str = ""

    def __init__(self, **params: Any):
        if params:
            raise TypeError(f"{type(self).__name__} got unknown parameter(s): {', '.join(sorted(params))}")
        self.plant: PlantDescription | None = None

    def reset(self, plant: PlantDescription) -> None:
        """Called once before the first step with the plant's description; tune here."""
        self.plant = plant

    def command(self, obs: Observation) -> float | ImpedanceCommand:
        """The PTO command for this step: a torque on the flap [N m] or an ImpedanceCommand."""
        raise NotImplementedError(f"{type(self).__name__} must implement command(obs)")

    def fixed_command(self) -> ImpedanceCommand | None:
        """After :meth:`reset`: the command of every step when it depends on nothing the steps
        observe (a linear law), else None (the default). A fixed command lets a batch run stay
        in compiled code; the twin asks every step either way."""
        return None

    @property
    def gains(self) -> dict[str, float]:
        """The controller's numeric settings (name -> SI value), for the run summary."""
        return {k: float(v) for k, v in vars(self).items()
                if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)}
