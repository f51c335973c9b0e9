"""Checks of the hydro database against the simulation it is to drive.

:func:`check_hydro` (the database is a usable pitch database, at the right depth)
and :func:`check_wave_band` (the sea lies inside the computed frequency band); both
raise :class:`HydroError`, one line naming the field at fault.
"""

from __future__ import annotations

import math

import numpy as np

from ..hydro.coefficients import HingeHydro
from ..waves import WaveField


class HydroError(ValueError):
    """The hydro database cannot be used for this simulation."""


def check_hydro(hydro: HingeHydro, water_depth: float | None = None) -> None:
    """Raise :class:`HydroError` if ``hydro`` cannot drive the pitch simulation.

    Checks: a HingeHydro of the pitch DOF (``meta['dof']``, if given, must be
    'pitch'; B and X must not be all zero), consistent finite arrays, positive
    inertia, and the water depth (when ``water_depth`` [m] is given).
    """
    if not isinstance(hydro, HingeHydro):
        raise HydroError(f"expected a HingeHydro, got {type(hydro).__name__}")
    dof = str(hydro.meta.get("dof", "pitch"))
    if "pitch" not in dof.lower():
        raise HydroError(f"hydro database is for DOF {dof!r}; the flap simulation needs 'pitch' about the hinge")
    nw = np.shape(hydro.omega)[0] if np.ndim(hydro.omega) == 1 else 0
    if nw < 4 or np.any(np.diff(hydro.omega) <= 0) or hydro.omega[0] <= 0:
        raise HydroError("hydro.omega must hold >= 4 positive, increasing frequencies [rad/s]")
    for name in ("added_mass", "radiation_damping", "added_mass_surge", "radiation_damping_surge"):
        arr = np.asarray(getattr(hydro, name))
        if arr.shape != (nw,) or not np.all(np.isfinite(arr)):
            raise HydroError(f"hydro.{name} must be {nw} finite values (one per frequency), got shape {arr.shape}")
    for name in ("excitation", "excitation_surge"):
        arr = np.asarray(getattr(hydro, name))
        if arr.ndim != 2 or arr.shape[0] != nw or not np.all(np.isfinite(arr)):
            raise HydroError(f"hydro.{name} must be finite, shape ({nw}, n_directions), got {arr.shape}")
    for name in ("added_mass_inf", "hydrostatic_stiffness", "inertia_hinge", "rho", "g",
                 "flap_width", "hinge_z", "flap_top_z", "water_depth"):
        if not math.isfinite(getattr(hydro, name)):
            raise HydroError(f"hydro.{name} must be finite, got {getattr(hydro, name)!r}")
    if not np.any(hydro.radiation_damping) and not np.any(hydro.excitation):
        raise HydroError("hydro database has no pitch coefficients (B and X all zero): pitch DOF missing?")
    if hydro.inertia_hinge <= 0 or hydro.inertia_hinge + hydro.added_mass_inf <= 0:
        raise HydroError(f"inertia about the hinge must be > 0 [kg m^2], got I_h = {hydro.inertia_hinge}, "
                         f"A_inf = {hydro.added_mass_inf}")
    if water_depth is not None and math.isfinite(water_depth) and \
            abs(water_depth - hydro.water_depth) > 1e-6 * max(1.0, water_depth):
        raise HydroError(f"hydro database is for water depth {hydro.water_depth} m, "
                         f"but the simulation is at {water_depth} m: recompute the hydro data")


def check_wave_band(hydro: HingeHydro, wave: WaveField) -> None:
    """Wave energy outside the hydro band would be dropped silently (X = 0 there)."""
    out = (wave.omega < hydro.omega[0]) | (wave.omega > hydro.omega[-1])
    var = wave.amplitude**2
    if var.sum() > 0 and var[out].sum() > 0.01 * var.sum():
        raise HydroError(f"{100 * var[out].sum() / var.sum():.1f} % of the wave variance lies outside the "
                         f"hydro band [{hydro.omega[0]:g}, {hydro.omega[-1]:g}] rad/s")
