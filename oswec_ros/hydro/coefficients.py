"""The hinge coefficients the time-domain solver uses: one flap (:class:`HingeHydro`) or N (:class:`ArrayHydro`).

Pitch about the hinge axis (y, through the hinge point), finite depth. Phase
convention: WEC-Sim / WAMIT ``e^{+i w t}``. A unit-amplitude wave
``eta = Re{exp(i w t)}`` at x = 0 gives the excitation moment
``M = Re{excitation_pitch * exp(i w t)}``. Capytaine's ``e^{-i w t}`` results
are conjugated once, where the database is built.

Surge coefficients are the surge force on the flap caused by the same pitch
motion (radiation) or by the waves (excitation), for the reported forces.

N flaps: ``added_mass[w, i, j]`` is the pitch moment on flap i per unit pitch acceleration of
flap j (influenced i, radiating j); the surge matrices give the surge force on flap i from the
pitch of flap j. Excitation ``[w, b, i]`` per unit wave amplitude of a wave whose crest passes
x = 0, y = 0 at t = 0 (so it carries each flap's position).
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


_SHARED = ("water_depth", "rho", "g", "flap_width", "hinge_z", "flap_top_z")


@dataclass(frozen=True)
class ArrayHydro:
    """Coefficients of N flaps (SI, ``e^{+i w t}``); shapes with nw frequencies, nb directions.

    omega (nw,) [rad/s]; wave_direction (nb,) [rad]; positions (N, 2) [m] flap centres (x, y)
    added_mass (nw, N, N) [kg m^2]; radiation_damping (nw, N, N) [N m s/rad]; added_mass_inf (N, N)
    excitation (nw, nb, N) complex [N m/m]
    added_mass_surge (nw, N, N) [kg m/rad]; radiation_damping_surge (nw, N, N) [N s/rad];
    added_mass_surge_inf (N, N); excitation_surge (nw, nb, N) complex [N/m]
    hydrostatic_stiffness (N,) [N m/rad]; inertia_hinge (N,) [kg m^2]
    water_depth, rho, g, flap_width, hinge_z, flap_top_z: as in HingeHydro (one design)
    """

    omega: np.ndarray
    wave_direction: np.ndarray
    positions: np.ndarray
    added_mass: np.ndarray
    radiation_damping: np.ndarray
    added_mass_inf: np.ndarray
    excitation: np.ndarray
    added_mass_surge: np.ndarray
    radiation_damping_surge: np.ndarray
    added_mass_surge_inf: np.ndarray
    excitation_surge: np.ndarray
    hydrostatic_stiffness: np.ndarray
    inertia_hinge: np.ndarray
    water_depth: float
    rho: float
    g: float
    flap_width: float
    hinge_z: float
    flap_top_z: float
    meta: dict = field(default_factory=dict)

    @property
    def n_flaps(self) -> int:
        return len(self.positions)

    def flap(self, i: int) -> HingeHydro:
        """Flap i's own coefficients as a :class:`HingeHydro` (its diagonal terms, its excitation).

        The couplings are left out: this is flap i *inside* the array with the others held
        still, what its own checks, PTO tuning and controller plant use. One instance per flap
        (its interpolation curves are built once)."""
        return self._flaps[i]

    @cached_property
    def _flaps(self) -> tuple[HingeHydro, ...]:
        return tuple(self._make_flap(i) for i in range(self.n_flaps))

    def _make_flap(self, i: int) -> HingeHydro:
        c = np.ascontiguousarray
        return HingeHydro(
            omega=self.omega, added_mass=c(self.added_mass[:, i, i]), radiation_damping=c(self.radiation_damping[:, i, i]),
            added_mass_inf=float(self.added_mass_inf[i, i]), excitation=c(self.excitation[:, :, i]),
            wave_direction=self.wave_direction, added_mass_surge=c(self.added_mass_surge[:, i, i]),
            radiation_damping_surge=c(self.radiation_damping_surge[:, i, i]),
            added_mass_surge_inf=float(self.added_mass_surge_inf[i, i]),
            excitation_surge=c(self.excitation_surge[:, :, i]),
            hydrostatic_stiffness=float(self.hydrostatic_stiffness[i]), inertia_hinge=float(self.inertia_hinge[i]),
            **{k: getattr(self, k) for k in _SHARED}, meta={**self.meta, "array_flap": i})

    @classmethod
    def from_hinge(cls, h: HingeHydro, position=(0.0, 0.0)) -> "ArrayHydro":
        """The one-flap array of a single-flap database (the same numbers, no copy of the physics)."""
        def mat(v):
            return np.asarray(v, float).reshape(-1, 1, 1)

        return cls(omega=h.omega, wave_direction=h.wave_direction, positions=np.asarray(position, float).reshape(1, 2),
                   added_mass=mat(h.added_mass), radiation_damping=mat(h.radiation_damping),
                   added_mass_inf=np.array([[h.added_mass_inf]]), excitation=np.asarray(h.excitation)[:, :, None],
                   added_mass_surge=mat(h.added_mass_surge), radiation_damping_surge=mat(h.radiation_damping_surge),
                   added_mass_surge_inf=np.array([[h.added_mass_surge_inf]]),
                   excitation_surge=np.asarray(h.excitation_surge)[:, :, None],
                   hydrostatic_stiffness=np.array([h.hydrostatic_stiffness]),
                   inertia_hinge=np.array([h.inertia_hinge]), **{k: getattr(h, k) for k in _SHARED},
                   meta=dict(h.meta))

    def excitation_at(self, omega, direction: float = 0.0) -> np.ndarray:
        """Pitch excitation (len(omega), N) per unit amplitude [N m/m] (each flap's HingeHydro.excitation_at)."""
        return np.stack([self.flap(i).excitation_at(omega, direction) for i in range(self.n_flaps)], axis=-1)

    @cached_property
    def _curves(self) -> dict:
        return {}

    def curve(self, name: str) -> Curve:
        """The :class:`~oswec_ros.hydro.interpolate.Curve` of the matrix ``name``, built on first use."""
        if name not in self._curves:
            kind = "damping" if name == "radiation_damping" else "added_mass"
            self._curves[name] = Curve(self.omega, getattr(self, name), kind)
        return self._curves[name]

    def added_mass_at(self, omega) -> np.ndarray:
        """A_ij(w) (len(omega), N, N) [kg m^2], each term's curve (:mod:`oswec_ros.hydro.interpolate`)."""
        return self.curve("added_mass")(np.atleast_1d(omega))

    def damping_at(self, omega) -> np.ndarray:
        """B_ij(w) (len(omega), N, N) [N m s/rad], each term's curve, the radiation kernels' own."""
        return self.curve("radiation_damping")(np.atleast_1d(omega))

    def coupling(self) -> np.ndarray:
        """Largest |B_ij| / sqrt(B_ii B_jj) over the band, (N, N) [-]: how strongly flap j radiates onto i."""
        b = self.radiation_damping
        d = np.sqrt(np.maximum(np.einsum("wii->wi", b), 1e-300))
        return np.max(np.abs(b) / (d[:, :, None] * d[:, None, :]), axis=0)
