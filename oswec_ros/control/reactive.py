"""Reactive built-in controllers: complex-conjugate control and WEC-Sim's PI velocity law.

Complex-conjugate control (Falnes, *Ocean Waves and Oscillating Systems*, 2002, ch. 6;
Nebel, 1992): the PTO impedance is the conjugate of the flap's intrinsic impedance,
``Z_pto = conj(Z_i(w))``. With ``M = -(c theta' + k theta)``, ``Z_pto = c - i k / w``,
so ``c = B(w)`` and ``k = w^2 (I_h + A(w)) - C_h``: the flap resonates at ``w`` and absorbs
the limit ``|X a|^2 / (8 B)`` there. In an irregular sea one frequency is chosen: the
peak frequency 2 pi / Tp by default (``frequency='energy'``: w_e = m0 / m_-1, or a number).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..frequency import frequency_response
from ..pto import ImpedanceCommand
from .base import Controller


def tuning_frequency(plant, frequency) -> float:
    """The frequency [rad/s] a reactive law is tuned at: 'peak', 'energy' or a number [rad/s]."""
    if isinstance(frequency, str):
        sea = plant.require_sea_state()
        if frequency == "peak":
            return 2.0 * math.pi / sea.tp
        if frequency == "energy":
            a2 = np.asarray(sea.amplitude, float) ** 2
            return float(np.sum(a2) / np.sum(a2 / sea.omega))
        raise ValueError(f"frequency must be 'peak', 'energy' or a number [rad/s], got {frequency!r}")
    if not float(frequency) > 0:
        raise ValueError(f"frequency must be > 0 [rad/s], got {frequency!r}")
    return float(frequency)


def conjugate_gains(hydro, omega: float) -> tuple[float, float]:
    """(damping [N m s/rad], stiffness [N m/rad]) of the complex conjugate of Z_i at ``omega`` [rad/s]."""
    b, a = float(hydro.damping_at(omega)), float(hydro.added_mass_at(omega))
    return b, omega**2 * (hydro.inertia_hinge + a) - hydro.hydrostatic_stiffness


def pitch_amplitude(hydro, sea, damping: float, stiffness: float) -> float:
    """Linear pitch amplitude measure [rad] in ``sea``: |Theta a| for a regular wave, the
    significant amplitude 2 sqrt(m0) for an irregular sea."""
    theta = np.abs(frequency_response(hydro, sea.omega, damping=damping, stiffness=stiffness,
                                      direction=sea.direction) * sea.amplitude)
    m0 = float(np.sum(theta**2) / 2.0)
    return math.sqrt(2.0 * m0) if sea.omega.size == 1 else 2.0 * math.sqrt(m0)


def stroke_damping(hydro, sea, damping: float, stiffness: float, stroke: float) -> float:
    """The smallest damping >= ``damping`` whose pitch amplitude measure stays within ``stroke`` [rad]."""
    if not math.isfinite(stroke) or pitch_amplitude(hydro, sea, damping, stiffness) <= stroke:
        return damping
    excess = lambda log_c: pitch_amplitude(hydro, sea, math.exp(log_c), stiffness) - stroke  # noqa: E731
    hi = math.log(max(damping, 1.0))
    while excess(hi) > 0:
        hi += 1.0
    return math.exp(brentq(excess, math.log(max(damping, 1.0)), hi, xtol=1e-6))


class Reactive(Controller):
    """Complex-conjugate control tuned at reset to the sea state, with the plant's limits.

    ``frequency``: 'peak' (default), 'energy' or [rad/s]. Under a stroke limit the damping
    is raised (stiffness kept) until the linear pitch amplitude measure
    (:func:`pitch_amplitude`) is within the stroke; the torque limit saturates the torque.
    """

    name = "reactive"

    def __init__(self, frequency="peak", **params):
        super().__init__(**params)
        self.frequency = frequency
        self.damping = self.stiffness = 0.0

    def reset(self, plant) -> None:
        super().reset(plant)
        w = tuning_frequency(plant, self.frequency)
        c, self.stiffness = conjugate_gains(plant.hydro, w)
        sea = plant.sea_state
        self.damping = c if sea is None else stroke_damping(plant.hydro, sea, c, self.stiffness,
                                                            plant.limits.stroke_limit)

    def fixed_command(self) -> ImpedanceCommand:
        return ImpedanceCommand(damping=self.damping, stiffness=self.stiffness)

    def command(self, obs) -> ImpedanceCommand:
        return self.fixed_command()


class PIVelocity(Controller):
    """PI control of the pitch rate about a zero reference, WEC-Sim's Controls example
    (``examples/Controls/Reactive``, also WecOptTool's PI controller):
    ``M = -(kp theta' + ki int theta' dt)``, kp [N m s/rad], ki [N m/rad].

    Gains default to the complex-conjugate ones at the sea's peak frequency. Unlike
    ``reactive`` it is a sampled torque: the integral is the controller's own (trapezoidal,
    from the observed rates) and the torque is held over the step.
    """

    name = "pi_velocity"

    def __init__(self, kp: float | None = None, ki: float | None = None, **params):
        super().__init__(**params)
        self.kp, self.ki = kp, ki
        self._integral = 0.0
        self._last_rate = None

    def reset(self, plant) -> None:
        super().reset(plant)
        if self.kp is None or self.ki is None:
            c, k = conjugate_gains(plant.hydro, tuning_frequency(plant, "peak"))
            self.kp = c if self.kp is None else float(self.kp)
            self.ki = k if self.ki is None else float(self.ki)
        self._integral, self._last_rate = 0.0, None

    def command(self, obs) -> float:
        if self._last_rate is not None:
            self._integral += 0.5 * (self._last_rate + obs.pitch_rate) * self.plant.dt
        self._last_rate = obs.pitch_rate
        return -(self.kp * obs.pitch_rate + self.ki * self._integral)
