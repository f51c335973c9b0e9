"""Hydrodynamics of the hinged flap: geometry -> Capytaine BEM -> hinge coefficients.

This sub-package is the only place that imports capytaine (it configures
logging at import, so nodes never import it on their hot path).
"""
from .coefficients import HingeHydro

__all__ = ["HingeHydro"]
