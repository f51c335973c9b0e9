"""The hydro database: BEM dataset -> hinge coefficients, IRFs, cache.

Public entry point: :func:`get_hydro`. It hashes everything that changes the
result (:func:`cache_key`), returns the cached database when there is one
(reading only the HDF5 file, no capytaine import: well under a second) and
otherwise runs the BEM sweep, post-processes it and writes

- ``<cache_dir>/<name>-<hash16>.h5``: WEC-Sim BEMIO layout + the hinge group
  (see :mod:`oswec_ros.hydro.bemio`);
- ``<cache_dir>/<name>-<hash16>.nc``: the Capytaine dataset (NetCDF).

Cache directory: the ``cache_dir`` argument, else ``$OSWEC_HYDRO_CACHE``,
else ``~/.cache/oswec_ros/hydro``.

Phase convention: the capytaine dataset is ``e^{-i w t}``; everything built
here (HingeHydro, BEMIO file) is ``e^{+i w t}`` (WAMIT / WEC-Sim): complex
excitation is conjugated once, in :func:`hinge_from_dataset`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from ..progress import Progress
from .coefficients import HingeHydro, HingeIrf
from .irf import excitation_irf, fine_damping, fit_state_space, ogilvie_round_trip, radiation_irf

LOG = logging.getLogger(__name__)

#: bump when a change of this package changes the numbers in the database
FORMAT_VERSION = 1
HINGE_DOF = "Hinge_pitch"
RIGID_DOFS = ("Surge", "Sway", "Heave", "Roll", "Pitch", "Yaw")

#: IRF settings [s]
IRF_T_END = 60.0
IRF_DT = 0.05
EXCITATION_T_END = 30.0


class HydroFileError(ValueError):
    """A hydro database file is missing, corrupt, or does not match the device."""


# ------------------------------------------------------------------ cache
def default_cache_dir() -> Path:
    env = os.environ.get("OSWEC_HYDRO_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "oswec_ros" / "hydro"


def capytaine_version() -> str:
    try:
        return metadata.version("capytaine")
    except metadata.PackageNotFoundError:  # pragma: no cover - capytaine is a dependency
        return "not installed"


def cache_key(device) -> tuple[str, dict]:
    """``(sha256 hex, payload)`` of everything that changes the database:
    geometry (and the bytes of any STL), mass properties (they set the
    restoring and the inertia), every hydro setting (mesh, frequencies,
    directions, rho, g), the water depth, the capytaine version and
    :data:`FORMAT_VERSION`. The device name and the PTO do not enter."""
    from .bem import GF_SETTINGS
    from .geometry import file_digest

    def part(model):
        d = model.model_dump(mode="json")
        if d.get("stl"):
            d["stl"] = {"sha256": file_digest(model.stl)}
        return d

    payload = {
        "format_version": FORMAT_VERSION,
        "capytaine": capytaine_version(),
        "green_function": GF_SETTINGS,
        "water_depth": device.water_depth,
        "flap": part(device.flap),
        "base": part(device.base),
        "mass": device.mass.model_dump(mode="json"),
        "hydro": device.hydro.model_dump(mode="json"),
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest(), payload


def cache_paths(device, cache_dir=None) -> tuple[str, Path, Path]:
    key, _ = cache_key(device)
    root = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    stem = f"{device.name}-{key[:16]}"
    return key, root / f"{stem}.h5", root / f"{stem}.nc"


# ------------------------------------------------------- post-processing
def natural_period(h: HingeHydro, *, max_iter: int = 200, tol: float = 1e-10):
    """Solve ``w_n = sqrt(C_h / (I_h + A(w_n)))`` by fixed-point iteration
    (A interpolated in the band, A_inf above it, A(w_min) below it).

    Returns ``(T_n [s], w_n [rad/s], A(w_n) [kg m^2])``; NaNs if ``C_h <= 0``.
    """
    c, i = h.hydrostatic_stiffness, h.inertia_hinge
    if not c > 0:
        return float("nan"), float("nan"), float("nan")

    def a_of(w):
        if w > h.omega[-1]:
            return h.added_mass_inf
        return float(np.interp(w, h.omega, h.added_mass))

    w = np.sqrt(c / (i + h.added_mass_inf))
    for _ in range(max_iter):
        w_new = np.sqrt(c / (i + a_of(w)))
        if abs(w_new - w) < tol * w:
            w = w_new
            break
        w = 0.5 * (w + w_new)  # damped: A(w) can be steep near the peak
    return float(2 * np.pi / w), float(w), a_of(w)


def _sel(da, **kw):
    return np.asarray(da.sel(**kw).values)


def hinge_from_dataset(ds, *, state_space: bool = True) -> HingeHydro:
    """Hinge coefficients (SI, ``e^{+i w t}``) and IRFs from a database dataset.

    ``ds`` is a capytaine dataset as written by :func:`get_hydro` (attrs
    ``oswec_ros`` holding the JSON of hydrostatics, inertia, geometry and
    provenance). Used for fresh results and for NetCDF files read back.
    """
    info = json.loads(ds.attrs["oswec_ros"])
    om_all = np.asarray(ds.omega.values, float)
    finite = np.isfinite(om_all)
    order = np.argsort(om_all[finite])
    w = om_all[finite][order]

    def rad(var, infl):
        v = _sel(ds[var], radiating_dof=HINGE_DOF, influenced_dof=infl)
        return v[finite][order], (float(v[~finite][0]) if (~finite).any() else float("nan"))

    a, a_inf = rad("added_mass", HINGE_DOF)
    b, _ = rad("radiation_damping", HINGE_DOF)
    a_s, a_s_inf = rad("added_mass", "Surge")
    b_s, _ = rad("radiation_damping", "Surge")
    dirs = np.asarray(ds.wave_direction.values, float)
    ex = ds.excitation_force.transpose("omega", "wave_direction", "influenced_dof")
    x = np.conj(_sel(ex, influenced_dof=HINGE_DOF)[finite][order])  # e^{-iwt} -> e^{+iwt}
    x_s = np.conj(_sel(ex, influenced_dof="Surge")[finite][order])

    hh = HingeHydro(
        omega=w, added_mass=a, radiation_damping=b, added_mass_inf=a_inf,
        excitation=x, wave_direction=dirs,
        added_mass_surge=a_s, radiation_damping_surge=b_s, added_mass_surge_inf=a_s_inf,
        excitation_surge=x_s,
        hydrostatic_stiffness=float(info["hydrostatics"]["C_hinge"]),
        inertia_hinge=float(info["inertia_hinge"]),
        water_depth=float(info["water_depth"]), rho=float(info["rho"]), g=float(info["g"]),
        flap_width=float(info["flap_width"]), hinge_z=float(info["hinge_z"]),
        flap_top_z=float(info["flap_top_z"]), meta=dict(info.get("meta", {})),
    )
    irf = compute_irf(hh, state_space=state_space)
    tn, wn, an = natural_period(hh)
    meta = dict(hh.meta)
    meta.update({"natural_period_s": tn, "natural_omega_rad_s": wn, "added_mass_at_natural_kg_m2": an,
                 "ogilvie_error_added_mass": irf.ogilvie_error_added_mass,
                 "ogilvie_error_damping": irf.ogilvie_error_damping})
    return _replace(hh, meta=meta, irf=irf)


def _replace(h, **kw):
    import dataclasses

    return dataclasses.replace(h, **kw)


def compute_irf(h: HingeHydro, *, state_space: bool = True, t_end: float = IRF_T_END,
                dt: float = IRF_DT, t_end_excitation: float = EXCITATION_T_END) -> HingeIrf:
    """Radiation kernels (pitch, surge coupling) with the Ogilvie round trip,
    excitation kernels, and optionally a state-space fit of the pitch kernel."""
    t = np.arange(0.0, t_end + 0.5 * dt, dt)
    k = radiation_irf(h.omega, h.radiation_damping, t)
    k_s = radiation_irf(h.omega, h.radiation_damping_surge, t)
    w_fine, _ = fine_damping(h.omega, h.radiation_damping)
    rt = ogilvie_round_trip(t, k, h.omega, h.added_mass, h.radiation_damping, h.added_mass_inf)
    te = np.arange(-t_end_excitation, t_end_excitation + 0.5 * dt, dt)
    f = excitation_irf(h.omega, h.excitation, te)
    f_s = excitation_irf(h.omega, h.excitation_surge, te)
    ss = None
    if state_space:
        try:
            fit = fit_state_space(t, k)
            ss = {"A": fit.A, "B": fit.B, "C": fit.C, "D": fit.D, "order": fit.order, "r2": fit.r2,
                  "stable": fit.stable}
        except ValueError as e:  # keep the database; the fit is optional
            LOG.warning("state-space fit of K failed: %s", e)
    return HingeIrf(t=t, K=k, K_surge=k_s, omega_fine=w_fine, t_excitation=te, f_excitation=f,
                    f_excitation_surge=f_s, ogilvie_error_added_mass=rt.error_added_mass,
                    ogilvie_error_damping=rt.error_damping, state_space=ss)


# -------------------------------------------------------------- building
def build_dataset(device, *, progress: Progress | None = None, geometry=None):
    """Run the BEM and attach to its dataset what the readers need (JSON attrs)."""
    from .bem import run_bem
    from .geometry import build_geometry

    t0 = time.perf_counter()
    geometry = geometry or build_geometry(device)
    t_geom = time.perf_counter() - t0
    ds, hst, info = run_bem(device, geometry, progress=progress)
    key, payload = cache_key(device)
    d = device.mass.cog_z - device.hinge_z
    meta = {
        **info,
        "hash": key, "device": device.name, "time_geometry_s": t_geom,
        "inertia_note": (f"pitch inertia about the hinge = I_cog + m d^2 = {device.mass.pitch_inertia_cog:.6g} "
                         f"+ {device.mass.mass:.6g} * {d:.6g}^2 = {device.pitch_inertia_hinge:.6g} kg m^2 "
                         f"(parallel-axis rule, d = cog_z - hinge_z)"),
        "restoring_note": (f"C_h = buoyancy {hst['C_hinge_buoyancy']:.6g} - gravity m g (z_G - z_h) "
                           f"{hst['C_hinge_gravity']:.6g} = {hst['C_hinge']:.6g} N m/rad"),
        "phase_convention": "e^{+i w t} (WAMIT / WEC-Sim); the NetCDF dataset keeps capytaine's e^{-i w t}",
        "key_payload": payload,
    }
    attrs = {
        "hydrostatics": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in hst.items()},
        "inertia_hinge": device.pitch_inertia_hinge, "mass": device.mass.mass, "cog_z": device.mass.cog_z,
        "pitch_inertia_cog": device.mass.pitch_inertia_cog,
        "water_depth": device.water_depth, "rho": device.hydro.rho, "g": device.hydro.g,
        "flap_width": device.flap.width, "hinge_z": device.hinge_z, "flap_top_z": device.flap.freeboard,
        "meta": meta,
    }
    ds.attrs["oswec_ros"] = json.dumps(attrs)
    return ds


def get_hydro(device, *, cache_dir=None, force: bool = False, progress: Progress | None = None) -> HingeHydro:
    """Hinge hydrodynamics of ``device``, from the cache or a fresh BEM sweep.

    ``meta`` of the result carries ``hash``, ``path`` (HDF5), ``netcdf_path``,
    ``nb_panels``, timings (``time_total_s``, ``time_solve_s``, ...),
    ``cache_hit`` and the natural period. ``progress`` (:mod:`oswec_ros.progress`): the BEM's.
    """
    from .bemio import read_hinge_h5, write_bemio_h5, write_netcdf

    t0 = time.perf_counter()
    key, h5_path, nc_path = cache_paths(device, cache_dir)
    if h5_path.is_file() and not force:
        try:
            h = read_hinge_h5(h5_path, expected_hash=key)
        except HydroFileError as e:
            LOG.warning("hydro cache %s unusable (%s): recomputing", h5_path, e)
        else:
            meta = dict(h.meta)
            meta.update({"cache_hit": True, "path": str(h5_path), "netcdf_path": str(nc_path),
                         "time_total_s": time.perf_counter() - t0})
            return _replace(h, meta=meta)

    ds = build_dataset(device, progress=progress)
    h = hinge_from_dataset(ds)
    h5_path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(h.meta)
    meta.update({"path": str(h5_path), "netcdf_path": str(nc_path)})
    h = _replace(h, meta=meta)
    tag = f".{os.getpid()}.{time.monotonic_ns()}.tmp"  # unique: two processes may build the same entry
    tmp_h5 = h5_path.with_name(h5_path.name + tag)
    tmp_nc = nc_path.with_name(nc_path.name + tag)
    write_bemio_h5(tmp_h5, ds, h)
    write_netcdf(tmp_nc, ds)
    os.replace(tmp_nc, nc_path)
    os.replace(tmp_h5, h5_path)  # last: its presence marks a complete entry
    meta["cache_hit"] = False
    meta["time_total_s"] = time.perf_counter() - t0
    return _replace(h, meta=meta)
