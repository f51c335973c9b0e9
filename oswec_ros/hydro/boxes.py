"""Generated geometry (``flap.stl`` / ``base.stl`` unset): box meshes of the flap and base.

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

capytaine is imported inside the functions that build meshes.
"""

from __future__ import annotations

import numpy as np

from .geometry_checks import CONTACT_TOL, flap_bottom_z


def _n(length: float, ps: float, even: bool) -> int:
    n = max(1, int(np.ceil(length / ps - 1e-9)))
    if even and n % 2:
        n += 1
    return n


def box_mesh(size, center, ps, *, missing=frozenset(), symmetric=True, name=None):
    """Box of ``size`` (x, y, z) at ``center`` [m] of ~``ps`` panels, without the ``missing`` sides."""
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


def lid_mesh(size_x, size_y, ps, *, x0=0.0, y0=0.0, symmetric=True, z=0.0):
    """Lid rectangle at ``z`` covering [x0 - sx/2, x0 + sx/2] x [y0 - sy/2, y0 + sy/2], normals down."""
    if symmetric:
        return _quarter_symmetric([(-size_x / 2, 0.0, -size_y / 2, 0.0)], z, ps, up=False, symmetric=True,
                                  name="lid")
    return _grid(x0 - size_x / 2, x0 + size_x / 2, y0 - size_y / 2, y0 + size_y / 2, z, ps, up=False)


def touching_boxes(device, ps, symmetric):
    """Flap and base hulls of a flap resting on the base: the shared part of the flap
    bottom and the base top is left out of both (no water there)."""
    f, b, zb = device.flap, device.base, flap_bottom_z(device)
    flap = box_mesh((f.thickness, f.width, -zb), (0.0, 0.0, 0.5 * zb), ps, missing={"top", "bottom"},
                    symmetric=symmetric, name="flap")
    base = box_mesh((b.length, b.width, b.height), (0.0, 0.0, -device.water_depth + 0.5 * b.height), ps,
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
