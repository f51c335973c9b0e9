"""Flap and base geometry from a :class:`~oswec_ros.config.DeviceConfig`.

Coordinates: x in the wave direction, y along the crest, z up from still water
(0 at the surface, ``-water_depth`` at the seabed). The hinge axis is the
y axis through ``(0, 0, hinge_z)``.

Generated geometry (``flap.stl`` / ``base.stl`` unset):

- flap: a box ``thickness x width`` from its bottom (:func:`flap_bottom_z`:
  ``flap.base_gap`` above the base top, or the hinge without a base) to the
  flap top; the BEM uses its wetted part (no top face);
- base: a box ``length x width x height`` resting on the seabed, without its
  bottom face (it lies on the seabed, a wall already);
- contact (``flap.base_gap`` = 0): the flap bottom and the base top are cut
  where they touch, both sides, so flap and base form one closed hull with no
  water between them; the parts that do not touch (a flap wider than the base,
  or the base's 2 cm overhang at the flap ends in WEC-Sim's geometry) stay;
- lid: a rectangle at z = 0 covering the flap's waterplane (interior free
  surface), which removes the irregular frequencies (the first one is near
  4.15 rad/s for the WEC-Sim flap, inside the default band);
- reflection symmetry about both vertical planes x = 0 and y = 0, which the
  BEM uses to cut the cost of a sweep by ~4.

Panel counts come from ``hydro.panel_size`` (target panel edge): each edge of
length L gets ``ceil(L / panel_size)`` panels, rounded up to an even number
along x and y for the symmetry.

Imported geometry (``flap.stl`` / ``base.stl`` set): the STL is read with a
small built-in reader (ASCII or binary; no meshio needed), placed in the
global frame with the WEC-Sim convention for body origins (the flap STL is
relative to the flap's centre of gravity ``(0, 0, mass.cog_z)``, the base STL
relative to the seabed point ``(0, 0, -water_depth)``), its triangles split
until no edge exceeds ``panel_size``, and clipped to the wetted part. Faces
where the flap rests on the base (WEC-Sim's flap bottom touches the base top)
are removed from both, as are faces lying on the seabed. No symmetry is used.

capytaine is imported inside the functions that build meshes, so importing
this module is cheap.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: two faces closer than this [m] are taken as touching (flap bottom on base top)
CONTACT_TOL = 1e-3


class GeometryError(ValueError):
    """The device geometry cannot be meshed: the message names the field."""


class StlError(GeometryError):
    """An STL file is missing, unreadable or not a usable surface."""


# ------------------------------------------------------------------ checks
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


# ----------------------------------------------------------------- STL I/O
def read_stl(path: str | Path, *, field_name: str = "stl") -> np.ndarray:
    """Triangles of an ASCII or binary STL file, shape (n, 3, 3) [m].

    Raises :class:`StlError` (naming ``field_name`` and the file) when the file
    is missing, empty, truncated or has no usable triangle.
    """
    path = Path(path)
    if not path.is_file():
        raise StlError(f"{field_name}: STL file {path} does not exist")
    data = path.read_bytes()
    if len(data) == 0:
        raise StlError(f"{field_name}: STL file {path} is empty")
    tris = None
    if len(data) >= 84:
        (n,) = struct.unpack("<I", data[80:84])
        if n > 0 and len(data) == 84 + 50 * n:
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=n, offset=84)
            tris = rec["v"].astype(float)
    if tris is None:
        try:
            text = data.decode("ascii")
        except UnicodeDecodeError:
            raise StlError(f"{field_name}: {path} is neither a valid binary STL (size does not match "
                           f"its triangle count) nor ASCII text") from None
        if not text.lstrip().lower().startswith("solid"):
            raise StlError(f"{field_name}: {path} is not an STL file (no 'solid' header)")
        verts = []
        for lineno, line in enumerate(text.splitlines(), 1):
            parts = line.split()
            if parts and parts[0].lower() == "vertex":
                try:
                    verts.append([float(p) for p in parts[1:4]])
                except ValueError:
                    raise StlError(f"{field_name}: {path} line {lineno}: bad vertex {line.strip()!r}") from None
                if len(parts) != 4:
                    raise StlError(f"{field_name}: {path} line {lineno}: bad vertex {line.strip()!r}")
        if len(verts) == 0 or len(verts) % 3:
            raise StlError(f"{field_name}: {path} has {len(verts)} vertices, not a whole number of "
                           f"triangles (truncated file?)")
        tris = np.asarray(verts, float).reshape(-1, 3, 3)
    if not np.all(np.isfinite(tris)):
        raise StlError(f"{field_name}: {path} has non-finite coordinates")
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    tris = tris[area > 1e-12]
    if len(tris) < 4:
        raise StlError(f"{field_name}: {path} has {len(tris)} non-degenerate triangles: not a closed surface")
    return tris


def write_stl(path: str | Path, triangles: np.ndarray, *, name: str = "oswec") -> Path:
    """Write triangles (n, 3, 3) as an ASCII STL with outward normals from the vertex order."""
    path = Path(path)
    tris = np.asarray(triangles, float)
    if tris.ndim != 3 or tris.shape[1:] != (3, 3) or len(tris) == 0:
        raise ValueError(f"write_stl: expected triangles of shape (n, 3, 3), got {tris.shape}")
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    lines = [f"solid {name}"]
    for n_, t in zip(nrm, tris):
        lines.append(f"  facet normal {n_[0]:.9e} {n_[1]:.9e} {n_[2]:.9e}")
        lines.append("    outer loop")
        lines.extend(f"      vertex {v[0]:.9e} {v[1]:.9e} {v[2]:.9e}" for v in t)
        lines.append("    endloop")
        lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def mesh_triangles(mesh) -> np.ndarray:
    """Triangulate a capytaine mesh (quads split along a diagonal) -> (n, 3, 3)."""
    full = mesh.merged() if hasattr(mesh, "merged") else mesh
    v = np.asarray(full.vertices)
    tris = []
    for face in full.faces:
        face = list(face)
        if len(face) == 4 and face[2] == face[3]:  # degenerate quad stored as a triangle
            face = face[:3]
        if len(face) == 3:
            tris.append(v[face])
        else:
            tris.append(v[[face[0], face[1], face[2]]])
            tris.append(v[[face[0], face[2], face[3]]])
    return np.asarray(tris)


def refine_triangles(tris: np.ndarray, max_edge: float, *, max_triangles: int = 200_000) -> np.ndarray:
    """Split triangles at the midpoint of their longest edge until every edge is
    at most ``max_edge`` (a constant-panel BEM accepts the hanging nodes)."""
    tris = np.asarray(tris, float)
    done = []
    while len(tris):
        e = np.stack([np.linalg.norm(tris[:, 1] - tris[:, 0], axis=1),
                      np.linalg.norm(tris[:, 2] - tris[:, 1], axis=1),
                      np.linalg.norm(tris[:, 0] - tris[:, 2], axis=1)], axis=1)
        ok = e.max(axis=1) <= max_edge * (1 + 1e-9)
        done.append(tris[ok])
        t, k = tris[~ok], e[~ok].argmax(axis=1)
        if len(t) == 0:
            break
        # rotate each triangle so that its longest edge is (v0, v1)
        idx = np.stack([k, (k + 1) % 3, (k + 2) % 3], axis=1)
        t = np.take_along_axis(t, idx[:, :, None], axis=1)
        m = 0.5 * (t[:, 0] + t[:, 1])
        tris = np.concatenate([np.stack([t[:, 0], m, t[:, 2]], axis=1),
                               np.stack([m, t[:, 1], t[:, 2]], axis=1)])
        if sum(len(d) for d in done) + len(tris) > max_triangles:
            raise GeometryError(f"hydro.panel_size ({max_edge} m) would split the STL into more than "
                                f"{max_triangles} panels: choose a coarser panel size")
    return np.concatenate(done)


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes (for the cache key of imported geometry)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# ---------------------------------------------------------------- geometry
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


def _n(length: float, ps: float, even: bool) -> int:
    n = max(1, int(np.ceil(length / ps - 1e-9)))
    if even and n % 2:
        n += 1
    return n


def _box(size, center, ps, *, missing=frozenset(), symmetric=True, name=None):
    import capytaine as cpt

    sx, sy, sz = size
    res = (_n(sx, ps, True), _n(sy, ps, True), _n(sz, ps, False))
    return cpt.mesh_parallelepiped(size=size, center=center, resolution=res, missing_sides=set(missing),
                                   reflection_symmetry=symmetric, name=name)


def _grid(x0, x1, y0, y1, z, ps, *, up):
    """Horizontal rectangle [x0, x1] x [y0, y1] at ``z`` of ~``ps`` panels, normals up or down."""
    import capytaine as cpt

    nx, ny = _n(x1 - x0, ps, False), _n(y1 - y0, ps, False)
    xs, ys = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
    verts = np.array([(x, y, z) for x in xs for y in ys])
    faces = []
    for i in range(nx):
        for j in range(ny):
            quad = [i * (ny + 1) + j, (i + 1) * (ny + 1) + j, (i + 1) * (ny + 1) + j + 1, i * (ny + 1) + j + 1]
            faces.append(quad if up else quad[::-1])  # counter-clockwise seen from above: normal +z
    return cpt.Mesh(vertices=verts, faces=faces, name="grid")


def _quarter_symmetric(rects, z, ps, *, up, symmetric, name):
    """Mesh of the rectangles ``(x0, x1, y0, y1)`` of the quarter x <= 0, y <= 0 at ``z``,
    reflected about x = 0 and y = 0 (nested as capytaine's own boxes); plain if not ``symmetric``."""
    from capytaine.meshes.symmetric_meshes import ReflectionSymmetricMesh

    quarter = _grid(*rects[0], z, ps, up=up)
    if len(rects) > 1:
        quarter = quarter.join_meshes(*[_grid(*r, z, ps, up=up) for r in rects[1:]], name=f"quarter_of_{name}")
    mesh = ReflectionSymmetricMesh(ReflectionSymmetricMesh(quarter, plane="yOz", name=f"half_of_{name}"),
                                   plane="xOz", name=name)
    return mesh if symmetric else mesh.merged()


def _frame(outer, inner):
    """Quarter rectangles (x <= 0, y <= 0) of the centred rectangle of half sizes ``outer``
    that the centred rectangle of half sizes ``inner`` does not cover [m]."""
    (ox, oy), (ix, iy) = outer, inner
    rects = []
    if oy > iy + CONTACT_TOL:
        rects.append((-ox, 0.0, -oy, -iy))
    if ox > ix + CONTACT_TOL:
        rects.append((-ox, -ix, -min(oy, iy), 0.0))
    return rects


def _lid(size_x, size_y, ps, *, x0=0.0, y0=0.0, symmetric=True, z=0.0):
    """Lid rectangle at ``z`` covering [x0 - sx/2, x0 + sx/2] x [y0 - sy/2, y0 + sy/2], normals down."""
    if symmetric:
        return _quarter_symmetric([(-size_x / 2, 0.0, -size_y / 2, 0.0)], z, ps, up=False, symmetric=True,
                                  name="lid")
    return _grid(x0 - size_x / 2, x0 + size_x / 2, y0 - size_y / 2, y0 + size_y / 2, z, ps, up=False)


def _touching_boxes(device, ps, symmetric):
    """Flap and base hulls of a flap resting on the base: the shared part of the flap
    bottom and the base top is left out of both (no water there)."""
    f, b, zb = device.flap, device.base, flap_bottom_z(device)
    flap = _box((f.thickness, f.width, -zb), (0.0, 0.0, 0.5 * zb), ps, missing={"top", "bottom"},
                symmetric=symmetric, name="flap")
    base = _box((b.length, b.width, b.height), (0.0, 0.0, -device.water_depth + 0.5 * b.height), ps,
                missing={"top", "bottom"}, symmetric=symmetric, name="base")
    flap_half, base_half = (0.5 * f.thickness, 0.5 * f.width), (0.5 * b.length, 0.5 * b.width)
    under_flap = _frame(flap_half, base_half)   # flap bottom beyond the base
    beside_flap = _frame(base_half, flap_half)  # base top beyond the flap
    if under_flap:
        flap = flap.join_meshes(_quarter_symmetric(under_flap, zb, ps, up=False, symmetric=symmetric,
                                                   name="flap_bottom"), name="flap")
    if beside_flap:
        base = base.join_meshes(_quarter_symmetric(beside_flap, zb, ps, up=True, symmetric=symmetric,
                                                   name="base_top"), name="base")
    return flap, base


def _mesh_from_triangles(tris, name):
    import capytaine as cpt

    tris = np.asarray(tris, float)
    verts, inv = np.unique(np.round(tris.reshape(-1, 3), 9), axis=0, return_inverse=True)
    return cpt.Mesh(vertices=verts, faces=inv.reshape(-1, 3).tolist(), name=name)


def _wetted(tris, depth):
    """Clip triangles to the fluid: below z = 0 (and above the seabed).

    Vertices within 1e-6 m of the surface or the seabed are snapped onto it first
    (float32 STL coordinates otherwise leave slivers), and slivers the clipping
    still makes (area below 1e-6 of the median) are dropped: they make NaNs in
    the Green function matrices.
    """
    tris = np.array(tris, float)
    z = tris[..., 2]
    z[np.abs(z) < 1e-6] = 0.0
    z[np.abs(z + depth) < 1e-6] = -depth
    m = _mesh_from_triangles(tris, "clip")
    m = m.immersed_part(water_depth=depth)
    out = mesh_triangles(m) if m.nb_faces else np.empty((0, 3, 3))
    if len(out):
        _, _, area = _tri_props(out)
        out = out[area > 1e-6 * np.median(area)]
    return out


def _tri_props(tris):
    c = tris.mean(axis=1)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    a = 0.5 * np.linalg.norm(n, axis=1)
    n = n / np.maximum(2 * a[:, None], 1e-300)
    return c, n, a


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
    # two generated boxes in contact are cut here; STL parts go through _remove_contact
    touching = b.present and not use_stl and f.base_gap < CONTACT_TOL

    # --- flap
    if f.stl is None:
        flap_full = _box((f.thickness, f.width, ztop - zb), (0.0, 0.0, 0.5 * (ztop + zb)), ps,
                         symmetric=symmetric, name="flap_full")
        flap = None if touching else _box((f.thickness, f.width, -zb), (0.0, 0.0, 0.5 * zb), ps,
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
        flap_full = _mesh_from_triangles(flap_all, "flap_full")
        zb = float(zmin)
        flap_tris = _wetted(flap_all, depth)

    # --- base
    base = base_full = None
    base_tris = None
    if b.present:
        if b.stl is None:
            base_full = _box((b.length, b.width, b.height), (0.0, 0.0, -depth + 0.5 * b.height), ps,
                             symmetric=symmetric, name="base_full")
            if touching:
                flap, base = _touching_boxes(device, ps, symmetric)
            else:
                base = _box((b.length, b.width, b.height), (0.0, 0.0, -depth + 0.5 * b.height), ps,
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
            base_full = _mesh_from_triangles(base_all, "base_full")
            base_tris = _wetted(base_all, depth)
        if base_tris is not None:
            c, n, _ = _tri_props(base_tris)
            base_tris = base_tris[~((np.abs(c[:, 2] + depth) < CONTACT_TOL) & (n[:, 2] < -0.9))]  # on the seabed

    if use_stl:
        if flap_tris is None:
            flap_tris = mesh_triangles(flap)
        if base_tris is not None:
            flap_tris, base_tris = _remove_contact(flap_tris, base_tris)
            base = _mesh_from_triangles(base_tris, "base")
        flap = _mesh_from_triangles(flap_tris, "flap")

    # --- lid over the flap's waterplane
    lid = None
    if hs.lid:
        if f.stl is None:
            lid = _lid(f.thickness, f.width, ps, symmetric=symmetric)
        else:
            wl = flap_tris.reshape(-1, 3)
            wl = wl[np.abs(wl[:, 2]) < 1e-6]
            if len(wl) >= 3:
                (x0, y0), (x1, y1) = wl[:, :2].min(axis=0), wl[:, :2].max(axis=0)
                lid = _lid(x1 - x0, y1 - y0, ps, x0=0.5 * (x0 + x1), y0=0.5 * (y0 + y1), symmetric=False)

    return HingeGeometry(flap=flap, base=base, lid=lid, flap_full=flap_full, base_full=base_full,
                         hinge_z=zh, flap_bottom_z=zb, flap_top_z=ztop, water_depth=depth, flap_width=f.width,
                         flap_thickness=f.thickness, symmetric=symmetric, source=source)


def _remove_contact(flap_tris, base_tris):
    """Drop the faces where the flap rests on the base.

    - a flat contact (coincident faces, opposite normals): both sides go;
    - a line contact (WEC-Sim's rounded flap bottom on the flat base top): base-top
      faces whose collocation point (centre) lies on or next to a flap edge in the
      contact plane go, else the Green function meets a singular pair (NaN).
    """
    cf, nf, _ = _tri_props(flap_tris)
    cb, nb, ab = _tri_props(base_tris)
    base_top = base_tris[..., 2].max()
    top = (np.abs(cb[:, 2] - base_top) < CONTACT_TOL) & (nb[:, 2] > 0.9)
    on_base = (np.abs(cf[:, 2] - base_top) < CONTACT_TOL) & (nf[:, 2] < -0.9)
    drop = np.zeros(len(base_tris), bool)
    if on_base.any():
        lo = flap_tris[on_base].reshape(-1, 3)[:, :2].min(axis=0) - CONTACT_TOL
        hi = flap_tris[on_base].reshape(-1, 3)[:, :2].max(axis=0) + CONTACT_TOL
        drop |= top & np.all((cb[:, :2] >= lo) & (cb[:, :2] <= hi), axis=1)
    # flap edges lying in the base-top plane
    a = flap_tris
    b = np.roll(flap_tris, -1, axis=1)
    in_plane = (np.abs(a[..., 2] - base_top) < CONTACT_TOL) & (np.abs(b[..., 2] - base_top) < CONTACT_TOL)
    if in_plane.any() and top.any():
        p0, p1 = a[in_plane], b[in_plane]
        c = cb[top]
        d = p1 - p0
        tt = np.clip(np.einsum("kij,ij->ki", c[:, None, :] - p0[None], d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300),
                     0.0, 1.0)
        dist = np.linalg.norm(c[:, None, :] - (p0[None] + tt[..., None] * d[None]), axis=2).min(axis=1)
        near = dist < np.maximum(CONTACT_TOL, 0.25 * np.sqrt(ab[top]))
        idx = np.flatnonzero(top)
        drop[idx[near]] = True
    return flap_tris[~on_base], base_tris[~drop]
