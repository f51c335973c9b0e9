"""Frequency domain of the flap about its hinge: impedance, response, passive power and its optimum (no ROS).

Linear theory, ``e^{+i w t}``: with a PTO of damping c and stiffness k, the pitch
``Theta`` per unit wave amplitude obeys ``(i w (Z_i + c) + k) Theta = X``. The coefficients
are the database's curves (:mod:`oswec_ros.hydro.interpolate`), the plant's own. Used by the
controllers' tuning (:mod:`oswec_ros.control`), the limits, the flap design and the AEP sweep;
the time domain (:mod:`oswec_ros.dynamics`) is checked against it.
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


def passive_mean_power(hydro: HingeHydro, sea_state, damping: float) -> float:
    """Frequency-domain mean absorbed power [W] of a passive damper ``damping`` [N m s/rad] in ``sea_state``
    (a :class:`oswec_ros.waves.WaveField`): ``P(c) = sum_j c |X_j a_j|^2 / (2 |Z_i(w_j) + c|^2)``
    (linear theory, no PTO stiffness)."""
    omega, amp = np.asarray(sea_state.omega, float), np.asarray(sea_state.amplitude, float)
    f2 = np.abs(hydro.excitation_at(omega, sea_state.direction) * amp) ** 2
    return float(np.sum(damping * f2 / (2.0 * np.abs(intrinsic_impedance(hydro, omega) + damping) ** 2)))


OPTIMAL_METHODS = ("spectral", "peak", "energy")


def optimal_passive_damping(hydro: HingeHydro, sea_state, method: str = "spectral") -> float:
    """Passive damping [N m s/rad] that maximises the mean absorbed power in ``sea_state``.

    ``method``:
    - 'spectral' (default): maximises the frequency-domain mean power summed over
      the wave components (:func:`passive_mean_power`); for one component this is exactly
      ``|Z_i(w)|``. This is the true optimum of a constant damping in the linear model, for
      any spectrum (Falnes, *Ocean Waves and Oscillating Systems*, 2002, sec. 6.2);
    - 'peak': ``|Z_i(w_p)|`` at the peak frequency 2 pi / tp (a common shortcut);
    - 'energy': ``|Z_i(w_e)|`` at the energy frequency w_e = m0 / m_{-1}.
    """
    from scipy.optimize import minimize_scalar

    omega, amp = np.asarray(sea_state.omega, float), np.asarray(sea_state.amplitude, float)
    if omega.size == 0 or not np.any(amp > 0):
        raise ValueError("optimal passive damping needs a sea state with wave energy")
    if method not in OPTIMAL_METHODS:
        raise ValueError(f"unknown optimal-damping method {method!r}; known: {', '.join(OPTIMAL_METHODS)}")
    if method == "peak":
        return float(abs(intrinsic_impedance(hydro, 2.0 * np.pi / sea_state.tp)))
    if method == "energy":
        w_e = np.sum(amp**2) / np.sum(amp**2 / omega)
        return float(abs(intrinsic_impedance(hydro, w_e)))
    z = intrinsic_impedance(hydro, omega)
    if omega.size == 1:
        return float(abs(z[0]))

    def minus_power(log_c):
        return -passive_mean_power(hydro, sea_state, np.exp(log_c))

    # P(c) is smooth and unimodal in log c; bracket it by the component impedances
    lo, hi = np.log(np.min(np.abs(z))) - 2.0, np.log(np.max(np.abs(z))) + 2.0
    res = minimize_scalar(minus_power, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return float(np.exp(res.x))
