"""Frequency domain of the flap about its hinge: intrinsic impedance and response (no ROS).

Linear theory, ``e^{+i w t}``: with a PTO of damping c and stiffness k, the pitch
``Theta`` per unit wave amplitude obeys ``(i w (Z_i + c) + k) Theta = X``. Used by
the PTO tuning (:mod:`oswec_ros.pto`), the flap design and the AEP sweep; the time
domain (:mod:`oswec_ros.dynamics`) is checked against it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .hydro.coefficients import HingeHydro


def intrinsic_impedance(hydro: HingeHydro, omega):
    """Intrinsic impedance ``Z_i = B + i (w (I_h + A(w)) - C_h / w)`` [N m s/rad] at ``omega`` [rad/s].

    A and B are the database's curves (:mod:`oswec_ros.hydro.interpolate`), the radiation kernel's B.
    """
    omega = np.asarray(omega, float)
    inertia = hydro.inertia_hinge + hydro.added_mass_at(omega)
    return hydro.damping_at(omega) + 1j * (omega * inertia - hydro.hydrostatic_stiffness / omega)


def frequency_response(hydro: HingeHydro, omega, *, damping: float = 0.0, stiffness: float = 0.0,
                       direction: float = 0.0):
    """Pitch per unit wave amplitude, ``Theta / a = X / (i w (Z_i + c) + k)`` [rad/m] (complex, e^{+iwt}).

    ``damping`` c [N m s/rad] and ``stiffness`` k [N m/rad] of a linear PTO.
    """
    omega = np.asarray(omega, float)
    z = intrinsic_impedance(hydro, omega) + damping
    return hydro.excitation_at(omega, direction) / (1j * omega * z + stiffness)
