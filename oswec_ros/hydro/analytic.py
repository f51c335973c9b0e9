"""A reference flap with exact closed forms (not a real flap): for tests, benchmarks and demos.

:func:`analytic_hydro` builds a :class:`HingeHydro` whose radiation is the
second-order model ``K^(s) = alpha s / (s^2 + 2 beta s + w0^2)``, so that the
radiation kernel (:func:`analytic_kernel`), the added mass and the damping are
known exactly and satisfy Kramers-Kronig; the excitation follows from the 2-D
Haskind relation. The time domain, the frequency domain and the AEP sweep are
checked against it without a BEM run.
"""

from __future__ import annotations

import numpy as np

from ..waves import group_velocity
from .coefficients import HingeHydro


def analytic_hydro(*, inertia: float = 5.0e6, added_mass_inf: float = 17.0e6,
                   stiffness: float = 6.44e6, radiation_gain: float = 40.0e6,
                   radiation_frequency: float = 1.0, radiation_decay: float = 0.8,
                   lever: float = 5.0, water_depth: float = 10.9, rho: float = 1000.0,
                   g: float = 9.81, flap_width: float = 18.0, hinge_z: float = -8.9,
                   flap_top_z: float = 2.1, omega=None) -> HingeHydro:
    """A HingeHydro with exact closed forms, for tests, demos and benchmarks (not a real flap).

    Radiation: the second-order model ``K^(s) = alpha s / (s^2 + 2 beta s + w0^2)``
    (alpha = ``radiation_gain`` [N m s/rad ... per s], w0 = ``radiation_frequency``
    [rad/s], beta = ``radiation_decay`` [1/s]), so that
    ``B(w) + i w (A(w) - A_inf) = K^(i w)`` holds exactly (Kramers-Kronig/Ogilvie),
    ``K(t) = alpha (p1 e^{p1 t} - p2 e^{p2 t}) / (p1 - p2)`` with p1,2 the poles.
    Excitation from the 2-D Haskind relation of a flap radiating to both sides,
    ``|X| = sqrt(2 rho g c_g W B)``, real and positive (in phase with the
    elevation at the flap). Surge coefficients: pitch ones over ``lever`` [m].
    Default numbers are of the order of the WEC-Sim flap's.
    """
    w = np.linspace(0.02, 30.0, 1500) if omega is None else np.asarray(omega, float)
    kr = radiation_gain * 1j * w / ((1j * w) ** 2 + 2 * radiation_decay * 1j * w + radiation_frequency**2)
    b = kr.real
    a = added_mass_inf + kr.imag / w
    x = np.sqrt(2.0 * rho * g * group_velocity(w, water_depth, g) * flap_width * b)[:, None] + 0j
    return HingeHydro(
        omega=w, added_mass=a, radiation_damping=b, added_mass_inf=added_mass_inf,
        excitation=x, wave_direction=np.array([0.0]), added_mass_surge=a / lever,
        radiation_damping_surge=b / lever, added_mass_surge_inf=added_mass_inf / lever,
        excitation_surge=x / lever, hydrostatic_stiffness=stiffness, inertia_hinge=inertia,
        water_depth=water_depth, rho=rho, g=g, flap_width=flap_width, hinge_z=hinge_z,
        flap_top_z=flap_top_z,
        meta={"source": "analytic second-order radiation model", "dof": "pitch",
              "radiation_poles": np.roots([1.0, 2 * radiation_decay, radiation_frequency**2]).tolist(),
              "radiation_gain": radiation_gain},
    )


def analytic_kernel(hydro: HingeHydro, t):
    """K(t) of an :func:`analytic_hydro` database [N m/rad/s per s], from its poles."""
    p1, p2 = hydro.meta["radiation_poles"]
    t = np.asarray(t, float)
    return (hydro.meta["radiation_gain"] * (p1 * np.exp(p1 * t) - p2 * np.exp(p2 * t)) / (p1 - p2)).real
