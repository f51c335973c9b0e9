"""A :class:`Controller` as a :class:`oswec_ros.pto.PtoModel`: what FlapSimulator.run and chain.simulate run.

:func:`plant_description` builds what ``reset(plant)`` receives; :class:`ControllerPto`
turns the simulator's flap state and sea state into an :class:`Observation`, calls
the controller, applies the torque limit, and times every call.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ..dynamics.radiation import KERNEL_DURATION, radiation_kernel
from ..hydro.coefficients import HingeHydro
from ..hydro.irf import fit_state_space
from ..pto import ImpedanceCommand
from ..waves import WaveField
from .base import Controller, Limits, Observation, PlantDescription
from .loader import load_controller


def plant_description(hydro: HingeHydro, dt: float, *, limits: Limits | None = None,
                      sea_state: WaveField | None = None, upwave_points=(),
                      kernel_duration: float = KERNEL_DURATION) -> PlantDescription:
    """The :class:`PlantDescription` of a flap stepped at ``dt`` [s] (radiation fitted in state space)."""
    kernel = radiation_kernel(hydro, dt, kernel_duration)
    t = dt * np.arange(kernel.pitch.size)
    radiation = fit_state_space(t, kernel.pitch, dt=dt)
    return PlantDescription(
        dt=float(dt), hydro=hydro, inertia=hydro.inertia_hinge + hydro.added_mass_inf,
        stiffness=hydro.hydrostatic_stiffness, natural_period=hydro.natural_period,
        radiation=radiation, excitation_omega=np.asarray(hydro.omega, float),
        excitation_rao=hydro.excitation_at(hydro.omega, 0.0), limits=limits or Limits(),
        sea_state=sea_state, upwave_points=tuple(float(x) for x in upwave_points))


def controller_pto(spec: str, params: dict, hydro: HingeHydro, dt: float, sea: WaveField | None,
                   limits: Limits) -> "ControllerPto":
    """The controller ``spec`` (:mod:`oswec_ros.control.loader`) built with ``params``, reset on the
    plant of ``hydro`` stepped at ``dt`` [s] in ``sea`` under ``limits``: what ``oswec simulate
    --controller`` and the twin's pto_controller node both run."""
    return ControllerPto(load_controller(spec, params), plant_description(hydro, dt, limits=limits, sea_state=sea))


class ControllerPto:
    """Runs a :class:`Controller` under the :class:`oswec_ros.pto.PtoModel` protocol.

    ``reset(plant)`` is called here once. A float command becomes
    ``ImpedanceCommand(torque_offset=torque)``; every command gets the plant's torque
    limit. ``step_times`` [s] holds the wall time of each ``controller.command`` call.
    """

    def __init__(self, controller: Controller, plant: PlantDescription):
        if not isinstance(controller, Controller):
            raise TypeError(f"{type(controller).__name__} is not an oswec_ros.control.Controller")
        self.controller, self.plant = controller, plant
        self.name = controller.name or _snake(type(controller).__name__)
        self.step_times: list[float] = []
        controller.reset(plant)

    @property
    def gains(self) -> dict[str, float]:
        return self.controller.gains

    def fixed_command(self, sea_state=None) -> None:
        return None  # a controller is asked every step

    def command(self, flap_state, sea_state=None) -> ImpedanceCommand:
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
        limit = self.plant.limits.torque_limit
        if isinstance(out, ImpedanceCommand):
            return replace(out, torque_limit=min(out.torque_limit, limit))
        try:
            torque = float(out)
        except (TypeError, ValueError):
            raise TypeError(f"{self.name}.command() must return a torque [N m] or an ImpedanceCommand, "
                            f"got {type(out).__name__}") from None
        return ImpedanceCommand(torque_offset=torque, torque_limit=limit)


def _snake(name: str) -> str:
    return "".join(f"_{c.lower()}" if c.isupper() and i else c.lower() for i, c in enumerate(name))
