"""Hydrodynamics of the hinged flap, alone or in an array: geometry -> Capytaine BEM -> hinge coefficients.

Entry points: :func:`get_hydro` (device config -> :class:`HingeHydro`, cached) and
:func:`get_array_hydro` (:class:`~oswec_ros.array.layout.FlapArray` -> :class:`ArrayHydro`,
cached). This sub-package is the only place that imports capytaine, and only inside
the functions that build meshes or run the BEM (capytaine configures logging
at import), so ``import oswec_ros.hydro`` stays cheap and a cache hit never
imports it.
"""
from .coefficients import ArrayHydro, HingeHydro, HingeIrf
from .database import cache_key, default_cache_dir, get_array_hydro, get_hydro
from .geometry import GeometryError, StlError
from .h5file import HydroFileError

__all__ = ["HingeHydro", "HingeIrf", "ArrayHydro", "get_hydro", "get_array_hydro", "cache_key", "default_cache_dir",
           "HydroFileError", "GeometryError", "StlError"]
