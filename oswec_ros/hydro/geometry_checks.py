"""Checks of a device's geometry before it is meshed, and what the meshers share.

The errors (:class:`GeometryError`, :class:`StlError`), the contact tolerance
and the z of the generated flap's bottom (:func:`flap_bottom_z`), in the frame
of :mod:`oswec_ros.hydro.geometry` (z up, 0 at still water) [m].
"""

from __future__ import annotations

import numpy as np

#: two faces closer than this [m] are taken as touching (flap bottom on base top)
CONTACT_TOL = 1e-3


class GeometryError(ValueError):
    """The device geometry cannot be meshed: the message names the field."""


class StlError(GeometryError):
    """An STL file is missing, unreadable or not a usable surface."""


def flap_bottom_z(device) -> float:
    """z [m] of the generated flap's bottom: ``flap.base_gap`` above the base top,
    or the hinge when there is no base."""
    if not device.base.present:
        return device.hinge_z
    return -device.water_depth + device.base.height + device.flap.base_gap


def check_device_geometry(device) -> None:
    """Raise :class:`GeometryError` naming the field when the geometry is unusable.

    The pydantic model already rejects most of these on load; this repeats the
    checks for objects built in code (``model_construct``, ``model_copy``) and
    adds those that only matter for meshing.
    """
    f, b, depth = device.flap, device.base, device.water_depth
    for name, value in (("water_depth", depth), ("flap.width", f.width),
                        ("flap.thickness", f.thickness), ("flap.hinge_height", f.hinge_height),
                        ("hydro.panel_size", device.hydro.panel_size)):
        if not (value > 0 and np.isfinite(value)):
            raise GeometryError(f"{name} must be a positive length (got {value!r} m)")
    if not (f.freeboard > 0):
        raise GeometryError(
            f"flap.freeboard must be > 0: the flap top must stand above still water "
            f"(got {f.freeboard!r} m, i.e. the top is below the surface)")
    if f.hinge_height >= depth:
        raise GeometryError(
            f"flap.hinge_height ({f.hinge_height} m) puts the hinge at or above the surface "
            f"(water_depth {depth} m)")
    if b.present:
        for name, value in (("base.width", b.width), ("base.length", b.length), ("base.height", b.height)):
            if not (value > 0 and np.isfinite(value)):
                raise GeometryError(f"{name} must be a positive length (got {value!r} m)")
        if b.height > f.hinge_height + 1e-9:
            raise GeometryError(
                f"base.height ({b.height} m) is taller than allowed: its top would be above the "
                f"hinge (flap.hinge_height {f.hinge_height} m) and cut through the flap")
    if device.hydro.panel_size > min(f.thickness, f.width, device.flap_height):
        raise GeometryError(
            f"hydro.panel_size ({device.hydro.panel_size} m) is larger than the flap itself "
            f"(thickness {f.thickness} m): choose a finer panel size")
    m = device.mass
    if not (device.hinge_z < m.cog_z < f.freeboard):
        raise GeometryError(
            f"mass.cog_z ({m.cog_z} m) must lie on the flap, between the hinge "
            f"({device.hinge_z} m) and the top ({f.freeboard} m)")
    if not (f.base_gap >= 0 and np.isfinite(f.base_gap)):
        raise GeometryError(f"flap.base_gap must be a length >= 0 (got {f.base_gap!r} m)")
    if f.base_gap > 0 and not b.present:
        raise GeometryError(f"flap.base_gap ({f.base_gap} m) needs a base (base.present is false)")
    if not flap_bottom_z(device) < min(0.0, m.cog_z):
        raise GeometryError(
            f"flap.base_gap ({f.base_gap} m) puts the flap bottom at z = {flap_bottom_z(device):g} m, "
            f"above the centre of gravity (mass.cog_z {m.cog_z} m) or still water")
