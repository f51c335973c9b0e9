"""The 1-DOF hinge coefficients the time-domain solver uses.

Pitch about the hinge axis (y, through the hinge point), finite depth. Phase
convention: WEC-Sim / WAMIT ``e^{+i w t}``. A unit-amplitude wave
``eta = Re{exp(i w t)}`` at x = 0 gives the excitation moment
``M = Re{excitation_pitch * exp(i w t)}``. Capytaine's ``e^{-i w t}`` results
are conjugated once, where the database is built.

Surge coefficients are the surge force on the flap caused by the same pitch
motion (radiation) or by the waves (excitation), for the reported forces.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .interpolate import Curve


@dataclass(frozen=True)
class HingeIrf:
    """Impulse response functions of the hinge coefficients (optional part of
    :class:`HingeHydro`).

    t : (nt,) [s], 0 .. t_end
    K : (nt,) [N m/rad/s]                 pitch radiation kernel, (2/pi) int B cos
    K_surge : (nt,) [N/rad/s]             surge force kernel from the pitch rate
    omega_fine : (nf,) [rad/s]            grid of the K integral (tail included)
    t_excitation : (ne,) [s]              -t_end .. t_end (non-causal)
    f_excitation : (ne, nb) [N m/(m s)]   pitch excitation kernel per direction
    f_excitation_surge : (ne, nb) [N/(m s)]
    ogilvie_error_added_mass : float [-]  max|A_rt - A| / max|A| over the band
    ogilvie_error_damping : float [-]     max|B_rt - B| / max|B|
    state_space : dict or None            {"A", "B", "C", "D", "order", "r2"}: K ~ C exp(A t) B
    """

    t: np.ndarray
    K: np.ndarray
    K_surge: np.ndarray
    omega_fine: np.ndarray
    t_excitation: np.ndarray
    f_excitation: np.ndarray
    f_excitation_surge: np.ndarray
    ogilvie_error_added_mass: float
    ogilvie_error_damping: float
    state_space: dict | None = None


@dataclass(frozen=True)
class HingeHydro:
    """Hydrodynamic and rigid-body coefficients of the flap about its hinge.

    Attributes (all SI)
    -------------------
    omega : (nw,) [rad/s]
    added_mass : (nw,) [kg m^2]                 pitch-pitch A(w)
    radiation_damping : (nw,) [N m s/rad]       pitch-pitch B(w)
    added_mass_inf : float [kg m^2]             A(inf)
    excitation : (nw, nb) complex [N m / m]     pitch excitation per unit wave amplitude
    wave_direction : (nb,) [rad]
    added_mass_surge : (nw,) [kg m / rad]       surge force per unit pitch acceleration
    radiation_damping_surge : (nw,) [N s / rad] surge force per unit pitch rate
    added_mass_surge_inf : float [kg m / rad]
    excitation_surge : (nw, nb) complex [N / m] surge excitation force per unit amplitude
    hydrostatic_stiffness : float [N m/rad]     net pitch restoring (buoyancy - gravity)
    inertia_hinge : float [kg m^2]              flap pitch inertia about the hinge
    water_depth : float [m]
    rho : float [kg/m^3]
    g : float [m/s^2]
    flap_width : float [m]                      for capture factor
    hinge_z : float [m]                         hinge height (z up, 0 at still water)
    flap_top_z : float [m]                      top of the flap, for surge displacement
    meta : dict                                 provenance (mesh, solver, hash, ...)
    irf : HingeIrf or None                      kernels computed with the database (optional)
    """

    omega: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    added_mass_inf: float
    excitation: np.ndarray
    wave_direction: np.ndarray
    added_mass_surge: np.ndarray
    radiation_damping_surge: np.ndarray
    added_mass_surge_inf: float
    excitation_surge: np.ndarray
    hydrostatic_stiffness: float
    inertia_hinge: float
    water_depth: float
    rho: float
    g: float
    flap_width: float
    hinge_z: float
    flap_top_z: float
    meta: dict = field(default_factory=dict)
    irf: "HingeIrf | None" = None

    @cached_property
    def natural_period(self) -> float:
        """Natural pitch period T_n [s] of :meth:`natural_mode` (NaN if the net restoring is not positive)."""
        return self.natural_mode()[0]

    def natural_mode(self, *, max_iter: int = 200, tol: float = 1e-10) -> tuple[float, float, float]:
        """Solve ``w_n = sqrt(C_h / (I_h + A(w_n)))`` by fixed-point iteration
        (A from :meth:`added_mass_at` in the band and below it, A_inf above it).

        Returns ``(T_n [s], w_n [rad/s], A(w_n) [kg m^2])``; NaNs if ``C_h <= 0``.
        """
        c, i = self.hydrostatic_stiffness, self.inertia_hinge
        if not c > 0:
            return float("nan"), float("nan"), float("nan")

        def a_of(w):
            return self.added_mass_inf if w > self.omega[-1] else float(self.added_mass_at(w))

        w = np.sqrt(c / (i + self.added_mass_inf))
        for _ in range(max_iter):
            w_new = np.sqrt(c / (i + a_of(w)))
            if abs(w_new - w) < tol * w:
                w = w_new
                break
            w = 0.5 * (w + w_new)  # damped: A(w) can be steep near the peak
        return float(2 * np.pi / w), float(w), a_of(w)

    # ------------------------------------------------ the coefficients at any frequency
    _CURVE_KINDS = {"added_mass": "added_mass", "radiation_damping": "damping", "excitation": "excitation",
                    "excitation_surge": "excitation"}

    @cached_property
    def _curves(self) -> dict:
        return {}

    def curve(self, name: str) -> Curve:
        """The :class:`~oswec_ros.hydro.interpolate.Curve` of the coefficient ``name``, built on first use."""
        if name not in self._curves:
            self._curves[name] = Curve(self.omega, getattr(self, name), self._CURVE_KINDS[name])
        return self._curves[name]

    def added_mass_at(self, omega):
        """Pitch added mass A(w) [kg m^2] at ``omega`` [rad/s] (:mod:`oswec_ros.hydro.interpolate`)."""
        return self.curve("added_mass")(omega)

    def damping_at(self, omega):
        """Pitch radiation damping B(w) [N m s/rad] at ``omega`` [rad/s], the radiation kernel's own
        curve (:mod:`oswec_ros.hydro.interpolate`)."""
        return self.curve("radiation_damping")(omega)

    def excitation_at(self, omega, direction: float = 0.0, surge: bool = False):
        """Excitation per unit amplitude at ``omega`` [rad/s] from the wave ``direction`` [rad],
        [N m/m] (or the surge force [N/m]); zero outside the computed band
        (:mod:`oswec_ros.hydro.interpolate`). A direction the database lacks is a ValueError."""
        j = int(np.argmin(np.abs(np.asarray(self.wave_direction) - direction)))
        if abs(self.wave_direction[j] - direction) > 1e-6:
            raise ValueError(f"wave direction {direction} rad not in the database "
                             f"(has {list(self.wave_direction)})")
        return self.curve("excitation_surge" if surge else "excitation")(omega)[..., j]
