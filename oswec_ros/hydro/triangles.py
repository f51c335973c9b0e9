"""Triangle soups, shape (n, 3, 3) [m]: the meshes of imported (STL) geometry.

To and from capytaine meshes, split until no edge exceeds the panel size,
clipped to the wetted part, and with the faces where the flap rests on the
base removed from both (:func:`remove_contact`).

capytaine is imported inside the functions that build meshes.
"""

from __future__ import annotations

import numpy as np

from .geometry_checks import CONTACT_TOL, GeometryError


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


def mesh_from_triangles(tris, name):
    """capytaine mesh of triangles (n, 3, 3) [m], vertices within 1e-9 m merged."""
    import capytaine as cpt

    tris = np.asarray(tris, float)
    verts, inv = np.unique(np.round(tris.reshape(-1, 3), 9), axis=0, return_inverse=True)
    return cpt.Mesh(vertices=verts, faces=inv.reshape(-1, 3).tolist(), name=name)


def wetted_part(tris, depth):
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
    m = mesh_from_triangles(tris, "clip")
    m = m.immersed_part(water_depth=depth)
    out = mesh_triangles(m) if m.nb_faces else np.empty((0, 3, 3))
    if len(out):
        _, _, area = triangle_props(out)
        out = out[area > 1e-6 * np.median(area)]
    return out


def triangle_props(tris):
    """Centres [m], unit normals (from the vertex order) and areas [m^2] of triangles (n, 3, 3)."""
    c = tris.mean(axis=1)
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    a = 0.5 * np.linalg.norm(n, axis=1)
    n = n / np.maximum(2 * a[:, None], 1e-300)
    return c, n, a


def remove_contact(flap_tris, base_tris):
    """Drop the faces where the flap rests on the base.

    - a flat contact (coincident faces, opposite normals): both sides go;
    - a line contact (WEC-Sim's rounded flap bottom on the flat base top): base-top
      faces whose collocation point (centre) lies on or next to a flap edge in the
      contact plane go, else the Green function meets a singular pair (NaN).
    """
    cf, nf, _ = triangle_props(flap_tris)
    cb, nb, ab = triangle_props(base_tris)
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
