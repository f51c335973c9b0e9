"""Hydrodynamics of the hinged flap: geometry -> Capytaine BEM -> hinge coefficients.

Entry point: :func:`get_hydro` (device config -> :class:`HingeHydro`, cached).
This sub-package is the only place that imports capytaine, and only inside
the functions that build meshes or run the BEM (capytaine configures logging
at import), so ``import oswec_ros.hydro`` stays cheap and a cache hit never
imports it.
"""
from .bemio import HydroFileError
from .coefficients import HingeHydro, HingeIrf
from .database import cache_key, default_cache_dir, get_hydro
from .geometry import GeometryError, StlError

__all__ = ["HingeHydro", "HingeIrf", "get_hydro", "cache_key", "default_cache_dir",
           "HydroFileError", "GeometryError", "StlError"]
