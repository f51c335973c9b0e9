"""A :class:`Controller` as a :class:`oswec_ros.pto.PtoModel`: what the plant and chain.simulate run.

:func:`plant_description` builds what ``reset(plant)`` receives; :class:`ControllerPto`
turns the simulator's flap state and sea state into an :class:`Observation`, calls
the controller and times every call. The plant applies the machine's limits.
"""

from __future__ import annotations

import math
import numbers
import time

import numpy as np

from ..hydro.coefficients import HingeHydro
from ..pto import ImpedanceCommand, Limits
from ..waves import WaveField
from .base import Controller, Observation, PlantDescription
from .registry import load_controller


def plant_description(hydro: HingeHydro, dt: float, *, limits: Limits | None = None,
                      sea_state: WaveField | None = None, upwave_points=()) -> PlantDescription:
    """The :class:`PlantDescription` of a flap stepped at ``dt`` [s] under ``limits`` in ``sea_state``."""
    return PlantDescription(
        dt=float(dt), hydro=hydro, inertia=hydro.inertia_hinge + hydro.added_mass_inf,
        stiffness=hydro.hydrostatic_stiffness, natural_period=hydro.natural_period,
        excitation_omega=np.asarray(hydro.omega, float),
        excitation_rao=hydro.excitation_at(hydro.omega, 0.0), limits=limits or Limits(),
        sea_state=sea_state, upwave_points=tuple(float(x) for x in upwave_points))


def controller_pto(spec: str, params: dict, hydro: HingeHydro, dt: float, sea: WaveField | None,
                   limits: Limits) -> "ControllerPto":
    """The controller ``spec`` (:mod:`oswec_ros.control.registry`) built with ``params``, reset on the
    plant of ``hydro`` stepped at ``dt`` [s] in ``sea`` under ``limits``: what ``oswec simulate``
    and the twin's pto_controller node both run."""
    return ControllerPto(load_controller(spec, params), plant_description(hydro, dt, limits=limits, sea_state=sea))


class ControllerPto:
    """Runs a :class:`Controller` under the :class:`oswec_ros.pto.PtoModel` protocol.

    ``reset(plant)`` is called here once. A number becomes ``ImpedanceCommand(torque_offset=torque)``;
    anything else but an ImpedanceCommand (a string, None, NaN) is a TypeError or ValueError
    naming the controller. ``step_times`` [s] holds the wall time of each ``controller.command``
    call; a controller with a fixed command (:meth:`Controller.fixed_command`) is not called
    per step in a batch run.
    """

    def __init__(self, controller: Controller, plant: PlantDescription):
        if not isinstance(controller, Controller):
            raise TypeError(f"{type(controller).__name__} is not an oswec_ros.control.Controller")
        self.controller, self.plant = controller, plant
        self.name = controller.name or _snake(type(controller).__name__)
        self.step_times: list[float] = []
        controller.reset(plant)
        self._fixed = controller.fixed_command()  # a linear law: the same command every step, no observation

    @property
    def gains(self) -> dict[str, float]:
        return self.controller.gains

    def fixed_command(self, sea_state=None) -> ImpedanceCommand | None:
        return self._fixed

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
        if self._fixed is not None:
            return self._fixed
        obs = self.observe(flap_state, sea_state)
        t0 = time.perf_counter()
        out = self.controller.command(obs)
        self.step_times.append(time.perf_counter() - t0)
        return self._as_command(out)

    def observe(self, flap_state, sea_state) -> Observation:
        t = float(flap_state.t)
        if isinstance(sea_state, WaveField):
            eta = float(sea_state.elevation(t)[0])
            g = self.plant.hydro.g
            upwave = tuple(float(sea_state.elevation_at(t, -x, g)[0]) for x in self.plant.upwave_points)
        else:
            eta, upwave = math.nan, tuple(math.nan for _ in self.plant.upwave_points)
        return Observation(time=t, step=int(flap_state.step), pitch=float(flap_state.pitch),
                           pitch_rate=float(flap_state.pitch_rate), pitch_acc=float(flap_state.pitch_acc),
                           elevation=eta, elevation_upwave=upwave)

    def _as_command(self, out) -> ImpedanceCommand:
        if isinstance(out, ImpedanceCommand):
            return out
        if not isinstance(out, numbers.Real) or isinstance(out, bool):
            raise TypeError(f"{self.name}.command() must return a torque [N m] or an ImpedanceCommand, "
                            f"got {type(out).__name__}")
        if not math.isfinite(out):
            raise ValueError(f"{self.name}.command() returned a torque of {out} N m")
        return ImpedanceCommand(torque_offset=float(out))


def _snake(name: str) -> str:
    return "".join(f"_{c.lower()}" if c.isupper() and i else c.lower() for i, c in enumerate(name))
