"""Multi-body Capytaine BEM of an array: every flap pitching about its own hinge, every base fixed.

One capytaine body holds the joined hulls (flaps and bases, each unit the single-flap geometry
of :func:`oswec_ros.hydro.geometry.build_geometry` moved to its centre) and the joined lids.
Flap i's dofs move only its own faces (``DofOnSubmesh``), named ``flap<i>__<dof>`` (1-based)
over :data:`oswec_ros.hydro.bem.ALL_DOFS`: the six rigid modes about its centre of gravity
and ``Hinge_pitch`` about its hinge (y axis through ``(x_i, y_i, hinge_z)``). So a flap's
radiation acts on every other flap and the diffraction sees the whole array (A_ij, B_ij,
X_i per heading). The meshes carry no reflection symmetry (a flap off y = 0 breaks it).

The frequency loop, the Green-function fall-back and the cache clearing are the single
flap's (:mod:`oswec_ros.hydro.bem`); hydrostatics are per flap and the same for every flap
(one design). Results keep capytaine's ``e^{-i w t}``; :func:`array_from_dataset`
conjugates the excitation to ``e^{+i w t}``.
"""

from __future__ import annotations

import json
import logging
import time

import numpy as np

from ..hydro.bem import (ALL_DOFS, GF_SETTINGS, HINGE_DOF, green_function_info, hydrostatics, inertia_matrix, omegas,
                         solve_sweep, stiffness_matrix)
from ..hydro.geometry import build_geometry
from ..progress import Progress
from .coefficients import ArrayHydro
from .layout import FlapArray

LOG = logging.getLogger(__name__)


def dof_name(flap: int, dof: str) -> str:
    """Name of dof ``dof`` of flap ``flap`` (0-based index; the name is 1-based)."""
    return f"flap{flap + 1}__{dof}"


def array_geometry(array: FlapArray):
    """The single-flap geometry of the design without symmetry (it is moved off its planes)."""
    device = array.device
    return build_geometry(device.model_copy(update={"hydro": device.hydro.model_copy(update={"symmetry": False})}))


def make_array_body(array: FlapArray, geometry=None):
    """The capytaine body of the array: joined hulls and lids, each flap's dofs on its own faces."""
    import capytaine as cpt
    from capytaine.bodies.dofs import DofOnSubmesh, RotationDof

    geometry = geometry or array_geometry(array)
    units = [geometry.flap] + ([geometry.base] if geometry.base is not None else [])
    parts, lids, dofs = [], [], {}
    for (x, y) in array.positions:
        parts += [mesh.translated((float(x), float(y), 0.0)) for mesh in units]
        if geometry.lid is not None:
            lids.append(geometry.lid.translated((float(x), float(y), 0.0)))
    # capytaine may merge or drop faces when joining: each flap's faces come from the returned masks
    joined, masks = parts[0].join_meshes(*parts[1:], return_masks=True, name=array.name) if len(parts) > 1 \
        else (parts[0], [np.ones(parts[0].nb_faces, bool)])
    lid = (lids[0].join_meshes(*lids[1:], name="lids") if len(lids) > 1 else lids[0]) if lids else None
    for i, (x, y) in enumerate(array.positions):
        faces = np.asarray(masks[i * len(units)], bool)
        cog = np.array([x, y, array.device.mass.cog_z])
        for name, dof in cpt.rigid_body_dofs(rotation_center=cog).items():
            dofs[dof_name(i, name)] = DofOnSubmesh(dof, faces)
        hinge = RotationDof(rotation_center=(float(x), float(y), geometry.hinge_z), direction=(0, 1, 0))
        dofs[dof_name(i, HINGE_DOF)] = DofOnSubmesh(hinge, faces)
    return cpt.FloatingBody(mesh=joined, lid_mesh=lid, dofs=dofs, name=array.name), geometry


def run_array_bem(array: FlapArray, *, progress: Progress | None = None, omega=None, wave_directions=None,
                  radiating: str = "all"):
    """Radiation (every dof, or ``radiating='hinge'``: the hinge dofs only; plus ``omega = inf``) and
    diffraction of the array. Returns ``(dataset, hydrostatics of one flap, info)`` as
    :func:`oswec_ros.hydro.bem.run_bem` does."""
    import capytaine as cpt

    t0 = time.perf_counter()
    body, geometry = make_array_body(array)
    hs, n = array.device.hydro, array.n_flaps
    w = omegas(hs) if omega is None else np.asarray(omega, float)
    dirs = list(hs.wave_directions if wave_directions is None else wave_directions)
    names = [dof_name(i, d) for i in range(n) for d in (ALL_DOFS if radiating == "all" else (HINGE_DOF,))]
    common = dict(water_depth=array.device.water_depth, rho=hs.rho, g=hs.g)
    t1 = time.perf_counter()
    ds, gf_used, t_solve = solve_sweep(body, names, w, dirs, common,
                                       f"[bold]BEM[/] {n} flaps, {body.mesh.nb_faces} panels", progress)
    hst = hydrostatics(array.device, geometry)
    ds = with_array_matrices(ds, array, geometry, hst)
    info = {"nb_panels": int(body.mesh.nb_faces), "nb_panels_per_flap": geometry.nb_panels,
            "nb_lid_panels": int(body.lid_mesh.nb_faces) if body.lid_mesh is not None else 0,
            "n_flaps": n, "n_omega": len(w), "wave_directions": dirs, "radiating": radiating,
            "green_function": green_function_info(w, gf_used),
            "time_setup_s": t1 - t0, "time_solve_s": t_solve, "time_per_frequency_s": t_solve / len(gf_used),
            "capytaine_version": cpt.__version__, "green_function_settings": dict(GF_SETTINGS)}
    return ds, hst, info


def with_array_matrices(ds, array: FlapArray, geometry, hst: dict):
    """``ds`` with capytaine's ``inertia_matrix`` and ``hydrostatic_stiffness`` over every flap's dofs:
    each flap's block is the single flap's (:func:`oswec_ros.hydro.bem.inertia_matrix`,
    :func:`~oswec_ros.hydro.bem.stiffness_matrix`), zero between flaps (no mechanical coupling)."""
    import xarray as xr

    n, k = array.n_flaps, len(ALL_DOFS)
    names = [dof_name(i, d) for i in range(n) for d in ALL_DOFS]

    def block(single):
        out = np.zeros((n * k, n * k))
        for i in range(n):
            out[i * k:(i + 1) * k, i * k:(i + 1) * k] = single
        return xr.DataArray(out, dims=("influenced_dof", "radiating_dof"),
                            coords={"influenced_dof": names, "radiating_dof": names}).sel(
            influenced_dof=ds.influenced_dof.values, radiating_dof=ds.radiating_dof.values)

    return ds.assign(
        inertia_matrix=block(inertia_matrix(array.device, geometry.hinge_z)).assign_attrs(
            units="kg, kg m, kg m^2", long_name="mass matrix of the flaps (rigid dofs about each centre of gravity)"),
        hydrostatic_stiffness=block(stiffness_matrix(hst)).assign_attrs(
            units="N/m, N, N m/rad", long_name="hydrostatic + gravity stiffness of the flaps"))


def array_from_dataset(ds) -> ArrayHydro:
    """The :class:`ArrayHydro` (``e^{+i w t}``) of an array dataset with its ``oswec_ros`` JSON attrs."""
    info = json.loads(ds.attrs["oswec_ros"])
    n = int(info["n_flaps"])
    om = np.asarray(ds.omega.values, float)
    finite = np.isfinite(om)
    order = np.argsort(om[finite])
    hinge = [dof_name(i, HINGE_DOF) for i in range(n)]
    surge = [dof_name(i, "Surge") for i in range(n)]

    def rad(var, infl):
        v = np.asarray(ds[var].sel(influenced_dof=infl, radiating_dof=hinge)
                       .transpose("omega", "influenced_dof", "radiating_dof").values, float)
        return v[finite][order], (v[~finite][0] if (~finite).any() else np.full((n, n), np.nan))

    def exc(infl):
        x = ds.excitation_force.sel(influenced_dof=infl).transpose("omega", "wave_direction", "influenced_dof")
        return np.conj(np.asarray(x.values)[finite][order])  # e^{-iwt} -> e^{+iwt}

    a, a_inf = rad("added_mass", hinge)
    a_s, a_s_inf = rad("added_mass", surge)
    meta = dict(info.get("meta", {}))
    return ArrayHydro(
        omega=om[finite][order], wave_direction=np.asarray(ds.wave_direction.values, float),
        positions=np.asarray(info["positions"], float), added_mass=a, radiation_damping=rad("radiation_damping", hinge)[0],
        added_mass_inf=a_inf, excitation=exc(hinge), added_mass_surge=a_s,
        radiation_damping_surge=rad("radiation_damping", surge)[0], added_mass_surge_inf=a_s_inf,
        excitation_surge=exc(surge), hydrostatic_stiffness=np.full(n, float(info["hydrostatics"]["C_hinge"])),
        inertia_hinge=np.full(n, float(info["inertia_hinge"])), water_depth=float(info["water_depth"]),
        rho=float(info["rho"]), g=float(info["g"]), flap_width=float(info["flap_width"]),
        hinge_z=float(info["hinge_z"]), flap_top_z=float(info["flap_top_z"]), meta=meta)
