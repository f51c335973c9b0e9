"""Flap and base geometry from a :class:`~oswec_ros.config.DeviceConfig`: the meshes for the BEM.

Coordinates: x in the wave direction, y along the crest, z up from still water
(0 at the surface, ``-water_depth`` at the seabed). The hinge axis is the
y axis through ``(0, 0, hinge_z)``.

Generated geometry (``flap.stl`` / ``base.stl`` unset): flap and base boxes, the
lid over the flap's waterplane and the x = 0 / y = 0 reflection symmetries, as
:mod:`oswec_ros.hydro.boxes` describes.

Imported geometry (``flap.stl`` / ``base.stl`` set): the STL is read with a
small built-in reader (:mod:`oswec_ros.hydro.stl`), placed in the global frame
with the WEC-Sim convention for body origins (the flap STL is relative to the
flap's centre of gravity ``(0, 0, mass.cog_z)``, the base STL relative to the
seabed point ``(0, 0, -water_depth)``), its triangles split until no edge
exceeds ``panel_size``, and clipped to the wetted part
(:mod:`oswec_ros.hydro.triangles`). Faces where the flap rests on the base
(WEC-Sim's flap bottom touches the base top) are removed from both, as are
faces lying on the seabed. No symmetry is used.

The checks and errors are in :mod:`oswec_ros.hydro.geometry_checks`; this module
re-exports them and the STL and triangle tools (the names imported from here).

capytaine is imported inside the functions that build meshes, so importing
this module is cheap.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .boxes import box_mesh, lid_mesh, touching_boxes
from .geometry_checks import CONTACT_TOL, GeometryError, StlError, check_device_geometry, flap_bottom_z
from .stl import file_digest, read_stl, write_stl
from .triangles import (mesh_from_triangles, mesh_triangles, refine_triangles, remove_contact, triangle_props,
                        wetted_part)

__all__ = ["HingeGeometry", "build_geometry", "CONTACT_TOL", "GeometryError", "StlError",
           "check_device_geometry", "flap_bottom_z", "file_digest", "read_stl", "write_stl",
           "mesh_triangles", "refine_triangles"]


@dataclass(frozen=True)
class HingeGeometry:
    """Meshes of one device, ready for the BEM.

    ``flap`` and ``base`` are the wetted hulls (capytaine meshes), ``lid`` the
    interior free-surface lid (or None); ``flap_full`` and ``base_full`` the
    whole closed surfaces for STL export. ``symmetric`` tells whether the
    meshes carry the x = 0 / y = 0 reflection symmetries.
    """

    flap: object
    base: object | None
    lid: object | None
    flap_full: object
    base_full: object | None
    hinge_z: float
    flap_bottom_z: float
    flap_top_z: float
    water_depth: float
    flap_width: float
    flap_thickness: float
    symmetric: bool
    source: dict = field(default_factory=dict)

    @property
    def hinge_point(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.hinge_z])

    @property
    def nb_panels(self) -> int:
        """Hull panels (flap + base), without the lid."""
        return self.flap.nb_faces + (self.base.nb_faces if self.base is not None else 0)

    @property
    def nb_lid_panels(self) -> int:
        return self.lid.nb_faces if self.lid is not None else 0

    def hull(self):
        """Joined hull mesh and the boolean mask of its flap faces."""
        if self.base is None:
            return self.flap, np.ones(self.flap.nb_faces, bool)
        mesh, (mflap, _mbase) = self.flap.join_meshes(self.base, return_masks=True, name="flap_and_base")
        return mesh, np.asarray(mflap, bool)

    def export_stl(self, out_dir: str | Path) -> dict[str, Path]:
        """Write ``flap.stl`` (and ``base.stl``) as triangulated ASCII STL, in
        the global frame (z up, 0 at still water) [m]."""
        out_dir = Path(out_dir)
        paths = {"flap": write_stl(out_dir / "flap.stl", mesh_triangles(self.flap_full), name="flap")}
        if self.base_full is not None:
            paths["base"] = write_stl(out_dir / "base.stl", mesh_triangles(self.base_full), name="base")
        return paths


def _stl_part(path, offset_z, field_name, ps):
    tris = read_stl(path, field_name=field_name) + np.array([0.0, 0.0, offset_z])
    return refine_triangles(tris, ps)


def build_geometry(device) -> HingeGeometry:
    """Meshes for the BEM from a device configuration (see the module docstring)."""
    check_device_geometry(device)
    f, b, hs = device.flap, device.base, device.hydro
    depth, zh, ztop, ps = device.water_depth, device.hinge_z, f.freeboard, hs.panel_size
    zb = flap_bottom_z(device)
    source = {"flap": "box", "base": ("box" if b.present else "none")}

    use_stl = f.stl is not None or (b.present and b.stl is not None)
    symmetric = hs.symmetry and not use_stl
    # two generated boxes in contact are cut here; STL parts go through remove_contact
    touching = b.present and not use_stl and f.base_gap < CONTACT_TOL

    # --- flap
    if f.stl is None:
        flap_full = box_mesh((f.thickness, f.width, ztop - zb), (0.0, 0.0, 0.5 * (ztop + zb)), ps,
                             symmetric=symmetric, name="flap_full")
        flap = None if touching else box_mesh((f.thickness, f.width, -zb), (0.0, 0.0, 0.5 * zb), ps,
                                              missing={"top"}, symmetric=symmetric, name="flap")
        flap_tris = None
    else:
        source["flap"] = str(f.stl)
        flap_all = _stl_part(f.stl, device.mass.cog_z, "flap.stl", ps)
        zmin, zmax = flap_all[..., 2].min(), flap_all[..., 2].max()
        if zmax <= 0.0:
            raise StlError(f"flap.stl: {f.stl} lies entirely below still water (top z = {zmax:.3f} m "
                           f"after placing its origin at the centre of gravity z = {device.mass.cog_z} m)")
        if zmin >= 0.0 or zmin < -depth - 1e-6:
            raise StlError(f"flap.stl: {f.stl} spans z = {zmin:.3f} .. {zmax:.3f} m: it must reach "
                           f"from below still water to above it and stay above the seabed (z = {-depth} m)")
        flap_full = mesh_from_triangles(flap_all, "flap_full")
        zb = float(zmin)
        flap_tris = wetted_part(flap_all, depth)

    # --- base
    base = base_full = None
    base_tris = None
    if b.present:
        if b.stl is None:
            base_full = box_mesh((b.length, b.width, b.height), (0.0, 0.0, -depth + 0.5 * b.height), ps,
                                 symmetric=symmetric, name="base_full")
            if touching:
                flap, base = touching_boxes(device, ps, symmetric)
            else:
                base = box_mesh((b.length, b.width, b.height), (0.0, 0.0, -depth + 0.5 * b.height), ps,
                                missing={"bottom"}, symmetric=symmetric, name="base")
            if use_stl:
                base_tris = mesh_triangles(base)
                base = None
        else:
            source["base"] = str(b.stl)
            base_all = _stl_part(b.stl, -depth, "base.stl", ps)
            if base_all[..., 2].min() < -depth - 1e-3 or base_all[..., 2].max() >= 0.0:
                raise StlError(f"base.stl: {b.stl} spans z = {base_all[..., 2].min():.3f} .. "
                               f"{base_all[..., 2].max():.3f} m once its origin is put on the seabed: "
                               f"it must stay between the seabed ({-depth} m) and the surface")
            base_full = mesh_from_triangles(base_all, "base_full")
            base_tris = wetted_part(base_all, depth)
        if base_tris is not None:
            c, n, _ = triangle_props(base_tris)
            base_tris = base_tris[~((np.abs(c[:, 2] + depth) < CONTACT_TOL) & (n[:, 2] < -0.9))]  # on the seabed

    if use_stl:
        if flap_tris is None:
            flap_tris = mesh_triangles(flap)
        if base_tris is not None:
            flap_tris, base_tris = remove_contact(flap_tris, base_tris)
            base = mesh_from_triangles(base_tris, "base")
        flap = mesh_from_triangles(flap_tris, "flap")

    # --- lid over the flap's waterplane
    lid = None
    if hs.lid:
        if f.stl is None:
            lid = lid_mesh(f.thickness, f.width, ps, symmetric=symmetric)
        else:
            wl = flap_tris.reshape(-1, 3)
            wl = wl[np.abs(wl[:, 2]) < 1e-6]
            if len(wl) >= 3:
                (x0, y0), (x1, y1) = wl[:, :2].min(axis=0), wl[:, :2].max(axis=0)
                lid = lid_mesh(x1 - x0, y1 - y0, ps, x0=0.5 * (x0 + x1), y0=0.5 * (y0 + y1), symmetric=False)

    return HingeGeometry(flap=flap, base=base, lid=lid, flap_full=flap_full, base_full=base_full,
                         hinge_z=zh, flap_bottom_z=zb, flap_top_z=ztop, water_depth=depth, flap_width=f.width,
                         flap_thickness=f.thickness, symmetric=symmetric, source=source)
