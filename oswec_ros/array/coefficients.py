"""The N-flap hinge coefficients: every flap's pitch about its own hinge, with the couplings.

Index convention: ``added_mass[w, i, j]`` is the pitch moment on flap i per unit pitch
acceleration of flap j (influenced i, radiating j); the surge matrices give the surge force
on flap i from the pitch of flap j. Excitation ``[w, b, i]`` per unit wave amplitude of a
wave whose crest passes x = 0, y = 0 at t = 0 (so it carries each flap's position). Phase
convention ``e^{+i w t}`` (WAMIT / WEC-Sim), as :class:`oswec_ros.hydro.HingeHydro`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..hydro.coefficients import HingeHydro
from ..hydro.interpolate import Curve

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
