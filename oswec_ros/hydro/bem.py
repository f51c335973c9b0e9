"""Capytaine BEM sweep of the hinged flap with the fixed base present, alone or in an array.

One capytaine body holds the joined hull (flap + base) and the interior lid.
Its degrees of freedom move only the flap faces (``DofOnSubmesh``), so the
base is present and fixed:

- ``Surge`` ... ``Yaw``: the six rigid-body modes of the flap about its centre
  of gravity (WEC-Sim's convention, written to the BEMIO file);
- ``Hinge_pitch``: the flap's rotation about the hinge axis (y through
  ``(0, 0, hinge_z)``), the one degree of freedom of the time-domain model.

Every dof is radiated (the LU decomposition of a frequency is shared, so the
extra right-hand sides are cheap) and every dof is an influenced force; the
pitch moment about the hinge and the surge force on the flap are the
``Hinge_pitch`` and ``Surge`` rows. Diffraction is solved for each configured
wave direction; excitation = Froude-Krylov + diffraction. ``omega = inf``
gives the infinite-frequency added mass.

An array (:class:`oswec_ros.array.layout.FlapArray`, :func:`run_array_bem`): one body of the
joined hulls (flaps and bases, each unit the single flap's geometry moved to its centre) and lids;
flap i's dofs move only its own faces, named ``flap<i>__<dof>`` (:func:`dof_name`, 1-based) over
:data:`ALL_DOFS`, its hinge the y axis through ``(x_i, y_i, hinge_z)``. So a flap's radiation acts
on every other flap and the diffraction sees the whole array (A_ij, B_ij, X_i per heading). The
meshes carry no reflection symmetry (a flap off y = 0 breaks it); hydrostatics are per flap, the
same for every flap (one design).

Green function (capytaine 3.0 traps, see ``shared/notes/capytaine.md``):
the default Delhommeau finite-depth evaluation fails at low kh (kh < ~0.1, the
lowest frequencies in 10.9 m of water); those frequencies fall back to
``Delhommeau(finite_depth_prony_decomposition_method="fortran")``, which
agrees with the default to ~1e-5 where both work but cannot do omega = inf.
After a failed evaluation the engine's one-entry matrix cache is reset (it
otherwise returns ``None`` for the next problem at that frequency).

Memory: ``NestedBlockCirculantMatrix.to_BlockCirculantMatrix`` is an
``lru_cache`` on the class, which keeps every frequency's matrices alive
(~85 MB per frequency at 1920 panels). It is cleared after every frequency.

Results keep capytaine's ``e^{-i w t}`` convention; the conversion to
WEC-Sim's ``e^{+i w t}`` happens once, in :mod:`oswec_ros.hydro.adapter`.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..progress import Progress, report
from ..array.layout import FlapArray
from .geometry import HingeGeometry, build_geometry

LOG = logging.getLogger(__name__)

#: Green function settings (part of the cache key). Single precision halves the
#: cost of a sweep on these machines and changes A, B, X by ~1e-6 (relative).
GF_SETTINGS = {"floating_point_precision": "float32"}

RIGID_DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")
HINGE_DOF = "Hinge_pitch"
ALL_DOFS = RIGID_DOFS + (HINGE_DOF,)


def omegas(hydro_settings) -> np.ndarray:
    """The sweep's frequencies [rad/s]: ``n_omega`` evenly spaced from
    ``omega_min`` to ``omega_max`` (even spacing suits the IRF quadrature)."""
    return np.linspace(hydro_settings.omega_min, hydro_settings.omega_max, hydro_settings.n_omega)


def clear_capytaine_caches() -> None:
    """Drop matrices that capytaine's class-level caches keep alive."""
    from capytaine.tools.block_circulant_matrices import NestedBlockCirculantMatrix

    NestedBlockCirculantMatrix.to_BlockCirculantMatrix.cache_clear()


def make_body(device, geometry: HingeGeometry):
    """The capytaine body: joined hull + lid, dofs on the flap faces only."""
    import capytaine as cpt
    from capytaine.bodies.dofs import DofOnSubmesh, RotationDof

    hull, flap_mask = geometry.hull()
    cog = np.array([0.0, 0.0, device.mass.cog_z])
    dofs = {name: DofOnSubmesh(dof, flap_mask)
            for name, dof in cpt.rigid_body_dofs(rotation_center=cog).items()}
    dofs[HINGE_DOF] = DofOnSubmesh(RotationDof(rotation_center=geometry.hinge_point, direction=(0, 1, 0)),
                                   flap_mask)
    return cpt.FloatingBody(mesh=hull, lid_mesh=geometry.lid, dofs=dofs, name=device.name)


def hydrostatics(device, geometry: HingeGeometry) -> dict:
    """Hydrostatic + gravity restoring of the flap, with its real mass and
    centre of gravity (never ``mass=None``: capytaine would then assume the
    displaced mass). Gauss-Legendre 2 quadrature, exact for a box.

    Returns the 6x6 matrix about the centre of gravity [N/m, N, N m/rad]
    (gravity gives no moment about the centre of gravity), the net pitch
    stiffness about the hinge [N m/rad] and its buoyancy and gravity parts,
    displaced volume [m^3] and centre of buoyancy [m].
    """
    import capytaine as cpt
    from capytaine.bodies.dofs import RotationDof

    rho, g = device.hydro.rho, device.hydro.g
    m, zg, zh = device.mass.mass, device.mass.cog_z, geometry.hinge_z
    cog = np.array([0.0, 0.0, zg])
    # clip once (a clipped mesh is returned as it is by immersed_part, so its quadrature points
    # are computed once instead of once per dof pair)
    full = geometry.flap_full.merged() if hasattr(geometry.flap_full, "merged") else geometry.flap_full
    mesh = full.immersed_part(water_depth=device.water_depth).with_quadrature("Gauss-Legendre 2")
    body6 = cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(rotation_center=cog),
                             mass=m, center_of_mass=cog, name="flap")
    c6 = body6.compute_hydrostatic_stiffness(rho=rho, g=g).values
    bodyh = cpt.FloatingBody(mesh=mesh, dofs={HINGE_DOF: RotationDof(rotation_center=(0, 0, zh), direction=(0, 1, 0))},
                             mass=m, center_of_mass=cog, name="flap_hinge")
    ch = float(bodyh.compute_hydrostatic_stiffness(rho=rho, g=g).values[0, 0])
    gravity = m * g * (zg - zh)
    immersed = body6.immersed_part()
    vol = float(immersed.volume)
    cb = np.asarray(immersed.center_of_buoyancy, float)
    return {"C6": c6, "C_hinge": ch, "C_hinge_buoyancy": ch + gravity,
            "C_hinge_gravity": gravity, "disp_vol": vol, "cb": cb,
            "waterplane_area": float(immersed.waterplane_area),
            "base": base_properties(geometry, device.water_depth)}


def base_properties(geometry: HingeGeometry, water_depth: float) -> dict | None:
    """Volume [m^3] and centre of buoyancy [m] of the fixed base (closed mesh), and its
    origin, the seabed point ``(0, 0, -water_depth)`` (WEC-Sim's base body origin); None without a base."""
    import capytaine as cpt

    if geometry.base_full is None:
        return None
    full = geometry.base_full.merged() if hasattr(geometry.base_full, "merged") else geometry.base_full
    body = cpt.FloatingBody(mesh=full, name="base")
    return {"disp_vol": float(body.volume), "cb": np.asarray(body.center_of_buoyancy, float).tolist(),
            "origin": [0.0, 0.0, -float(water_depth)]}


def stiffness_matrix(hst: dict) -> np.ndarray:
    """Hydrostatic + gravity stiffness over :data:`ALL_DOFS` from :func:`hydrostatics`: the rigid
    6x6 block about the centre of gravity and the hinge's C_h. The rigid-hinge coupling is NaN:
    capytaine cannot evaluate rotations about two centres, and the pair is no model of the
    hinged flap (the hinge's reaction holds the net buoyancy)."""
    c7 = np.full((7, 7), np.nan)
    c7[:6, :6], c7[6, 6] = hst["C6"], hst["C_hinge"]
    return c7


def inertia_matrix(device, hinge_z: float) -> np.ndarray:
    """Mass matrix of the flap over :data:`ALL_DOFS` [kg, kg m, kg m^2].

    The rigid dofs are about the centre of gravity; the hinge mode is the
    motion field ``d * Surge + Pitch`` (d = cog_z - hinge_z), so its row is
    ``(m d, 0, 0, 0, I_cog, 0, I_cog + m d^2)``. Roll and yaw inertias are not
    part of the device model: NaN (use the hinge dof, or give them yourself).
    """
    m, i_cog = device.mass.mass, device.mass.pitch_inertia_cog
    d = device.mass.cog_z - hinge_z
    mat = np.diag([m, m, m, np.nan, i_cog, np.nan, i_cog + m * d * d])
    mat[6, 0] = mat[0, 6] = m * d
    mat[6, 4] = mat[4, 6] = i_cog
    return mat


def with_body_matrices(ds, inertia: np.ndarray, stiffness: np.ndarray):
    """``ds`` with capytaine's ``inertia_matrix`` and ``hydrostatic_stiffness`` over
    :data:`ALL_DOFS` (what ``capytaine.post_pro.rao`` needs)."""
    import xarray as xr

    def var(values, long_name, units):
        da = xr.DataArray(values, dims=("influenced_dof", "radiating_dof"),
                          coords={"influenced_dof": list(ALL_DOFS), "radiating_dof": list(ALL_DOFS)},
                          attrs={"long_name": long_name, "units": units})
        return da.sel(influenced_dof=ds.influenced_dof.values, radiating_dof=ds.radiating_dof.values)

    return ds.assign(
        inertia_matrix=var(inertia, "mass matrix of the flap (rigid dofs about the centre of gravity)",
                           "kg, kg m, kg m^2"),
        hydrostatic_stiffness=var(stiffness, "hydrostatic + gravity stiffness of the flap (rigid dofs "
                                  "about the centre of gravity)", "N/m, N, N m/rad"))


def _solve_frequency(solvers, problems):
    """Solve the problems of one frequency; returns (results, name of the Green function used)."""
    from capytaine.green_functions.abstract_green_function import GreenFunctionEvaluationError

    last_error = None
    for name, solver in solvers:
        try:
            return [solver.solve(p, keep_details=False, _check_wavelength=False) for p in problems], name
        except (GreenFunctionEvaluationError, NotImplementedError) as e:
            last_error = e
            # capytaine keeps the inputs of the failed evaluation as a cache key with
            # no matrices behind it: forget both before the next attempt.
            solver.engine.last_computed_inputs = None
            solver.engine.last_computed_matrices = None
    raise RuntimeError(f"BEM failed at omega = {problems[0].omega} rad/s with every Green function: {last_error}")


def solve_sweep(body, dofs, w, dirs, common: dict, label: str, progress: Progress | None = None):
    """Radiation of ``dofs`` at ``omega = inf`` and at every ``w`` [rad/s], diffraction for every
    heading of ``dirs`` [rad], each frequency with the Green function that works there
    (:func:`_solve_frequency`); ``common``: water_depth [m], rho, g. Returns (the assembled capytaine
    dataset, the Green function used per frequency, the solve time [s])."""
    import capytaine as cpt

    solvers = [("default", cpt.BEMSolver(green_function=cpt.Delhommeau(**GF_SETTINGS))),
               ("fortran_prony", cpt.BEMSolver(green_function=cpt.Delhommeau(
                   finite_depth_prony_decomposition_method="fortran", **GF_SETTINGS)))]
    freqs = [np.inf] + list(w)
    results, gf_used = [], []
    t1 = time.perf_counter()
    report(progress, 0, len(freqs), label)
    try:
        for done, om in enumerate(freqs, start=1):
            pbs = [cpt.RadiationProblem(body=body, radiating_dof=d, omega=om, **common) for d in dofs]
            if np.isfinite(om):
                pbs += [cpt.DiffractionProblem(body=body, wave_direction=float(b), omega=om, **common) for b in dirs]
            order = solvers if np.isfinite(om) else solvers[:1]  # the fortran Prony cannot do omega = inf
            res, name = _solve_frequency(order, pbs)
            results.extend(res)
            gf_used.append(name)
            clear_capytaine_caches()
            report(progress, done, len(freqs), label)
    finally:
        clear_capytaine_caches()
    t_solve = time.perf_counter() - t1
    cpt_log = logging.getLogger("capytaine")
    level = cpt_log.level
    cpt_log.setLevel(logging.ERROR)  # "no uniquely defined rotation center": several on purpose (cog, hinge)
    try:
        ds = cpt.assemble_dataset(results, hydrostatics=False)
    finally:
        cpt_log.setLevel(level)
    return ds, gf_used, t_solve


def green_function_info(w, gf_used: list[str]) -> dict:
    """The info dict's record of the Green function used at omega = inf and where the fallback was."""
    return {"inf": gf_used[0], "fortran_prony_omegas": [float(o) for o, n in zip(w, gf_used[1:]) if n != "default"]}


def run_bem(device, geometry: HingeGeometry | None = None, *, progress: Progress | None = None,
            omega: np.ndarray | None = None, wave_directions=None, radiating=ALL_DOFS):
    """Radiation (``radiating`` dofs, plus ``omega = inf``) and diffraction sweep.

    ``progress`` (:mod:`oswec_ros.progress`): the frequencies solved.
    Returns ``(dataset, hydrostatics, info)``: the capytaine dataset
    (``e^{-i w t}``), the dict of :func:`hydrostatics`, and a dict of timings,
    panel counts and the Green function used at each frequency.
    """
    import capytaine as cpt

    t0 = time.perf_counter()
    geometry = geometry or build_geometry(device)
    body = make_body(device, geometry)
    hs = device.hydro
    w = omegas(hs) if omega is None else np.asarray(omega, float)
    dirs = list(hs.wave_directions if wave_directions is None else wave_directions)
    common = dict(water_depth=device.water_depth, rho=hs.rho, g=hs.g)

    t_setup = time.perf_counter() - t0
    ds, gf_used, t_solve = solve_sweep(body, radiating, w, dirs, common, f"[bold]BEM[/] {geometry.nb_panels} panels",
                                       progress)
    hst = hydrostatics(device, geometry)
    ds = with_body_matrices(ds, inertia_matrix(device, geometry.hinge_z), stiffness_matrix(hst))
    info = {
        "nb_panels": geometry.nb_panels, "nb_flap_panels": geometry.flap.nb_faces,
        "nb_base_panels": geometry.base.nb_faces if geometry.base is not None else 0,
        "nb_lid_panels": geometry.nb_lid_panels, "symmetric": geometry.symmetric,
        "n_omega": len(w), "wave_directions": dirs,
        "green_function": green_function_info(w, gf_used),
        "time_setup_s": t_setup, "time_solve_s": t_solve, "time_per_frequency_s": t_solve / len(gf_used),
        "capytaine_version": cpt.__version__, "geometry_source": geometry.source,
        "green_function_settings": dict(GF_SETTINGS),
    }
    return ds, hst, info


# ------------------------------------------------------------------ arrays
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
    :func:`run_bem` does."""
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
    each flap's block is the single flap's (:func:`inertia_matrix`,
    :func:`stiffness_matrix`), zero between flaps (no mechanical coupling)."""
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
