"""Hydro database files of one flap: WEC-Sim BEMIO HDF5 (h5py) and Capytaine NetCDF.

An array's files: :mod:`.bemio_array`; the HDF5 primitives both use: :mod:`.h5file`.

HDF5 layout (as WEC-Sim's ``writeBEMIOH5.m`` writes it, read by
``readBEMIOH5.m``; MATLAB reverses dimension order, so in h5py ``all[i, j, f]``
is the force in dof i from motion in dof j at frequency f). Two bodies, as
WEC-Sim's OSWEC example reads them: ``body1`` = the flap, 6 rigid dofs about its
centre of gravity (global dofs 1-6); ``body2`` = the fixed base (dofs 7-12): its
geometry (volume, centre of buoyancy, origin on the seabed) and zero coefficients
of body1's shapes (the BEM keeps it fixed: it radiates nothing, the wave force on
it is not computed); every row block is 6 x 12. Normalised as BEMIO: ``A/rho``,
``B/(rho w)``, ``X/(rho g)``, ``C/(rho g)``, ``K/rho``, excitation IRF
``/(rho g)``; wave directions in degrees; ``e^{+i w t}`` phases.

    /simulation_parameters/{scaled, g, rho, T, w, water_depth, wave_dir}
    /bem_data/code
    /body{1,2}/properties/{name, body_number, cg, cb, disp_vol, dof, dof_start, dof_end}
    /body{1,2}/hydro_coeffs/linear_restoring_stiffness
    /body{1,2}/hydro_coeffs/added_mass/{all, inf_freq}
    /body{1,2}/hydro_coeffs/radiation_damping/all
    /body{1,2}/hydro_coeffs/radiation_damping/impulse_response_fun/{K, t, w}
    /body{1,2}/hydro_coeffs/radiation_damping/state_space/{A/all, B/all, C/all, D/all, K/all, it, r2t, conv}
    /body{1,2}/hydro_coeffs/excitation/{re, im, mag, phase}
    /body{1,2}/hydro_coeffs/excitation/{scattering, froude-krylov}/{re, im, mag, phase}
    /body{1,2}/hydro_coeffs/excitation/impulse_response_fun/{f, t, w}

The Capytaine NetCDF is capytaine's dataset with ``inertia_matrix`` and
``hydrostatic_stiffness`` over its 7 dofs (:func:`oswec_ros.hydro.bem.with_body_matrices`).

Extension (ignored by WEC-Sim): ``/hinge/...``, the 1-DOF hinge coefficients
the time-domain solver uses, in SI units (each dataset has a ``units``
attribute), with ``/hinge/irf/...``; the root attributes ``oswec_ros_hash``
and ``oswec_ros_meta`` (JSON provenance).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .adapter import EXCITATION_T_END, IRF_DT, IRF_T_END, hinge_from_dataset
from .bem import HINGE_DOF, RIGID_DOFS
from .coefficients import HingeHydro, HingeIrf
from .h5file import (HydroFileError, check_hash, json_default, open_h5, put_dataset, put_excitation, put_irf, put_text,
                     read_dataset, write_body_properties, write_fixed_body, write_simulation_parameters)
from .irf import excitation_irf, fine_damping, fit_state_space, radiation_irf

#: samples of the file's IRFs: the database's time spans at its step IRF_DT
BEMIO_IRF_NT = round(IRF_T_END / IRF_DT) + 1
BEMIO_EX_NT = round(2 * EXCITATION_T_END / IRF_DT) + 1


# ------------------------------------------------------------------ write
def write_bemio_h5(path, ds, h: HingeHydro) -> Path:
    """Write the BEMIO layout (flap: 6 dofs about its centre of gravity; fixed base) and the hinge group."""
    import h5py

    path = Path(path)
    info = json.loads(ds.attrs["oswec_ros"])
    rho, g = info["rho"], info["g"]
    om_all = np.asarray(ds.omega.values, float)
    fin = np.isfinite(om_all)
    order = np.argsort(om_all[fin])
    w = om_all[fin][order]
    dirs = np.asarray(ds.wave_direction.values, float)
    dofs = list(RIGID_DOFS)

    def mat(var):  # (omega, influenced, radiating) -> (i, j, omega)
        da = ds[var].sel(influenced_dof=dofs, radiating_dof=dofs).transpose("influenced_dof", "radiating_dof", "omega")
        v = np.asarray(da.values, float)
        return v[:, :, fin][:, :, order], v[:, :, ~fin][:, :, 0]

    a_all, a_inf = mat("added_mass")
    b_all, _ = mat("radiation_damping")

    def exc(var):  # -> (i, beta, omega), conjugated to e^{+iwt}
        da = ds[var].sel(influenced_dof=dofs).transpose("influenced_dof", "wave_direction", "omega")
        return np.conj(np.asarray(da.values)[:, :, fin][:, :, order])

    x_all, sc_all, fk_all = exc("excitation_force"), exc("diffraction_force"), exc("Froude_Krylov_force")
    hst = info["hydrostatics"]

    # radiation IRF of every pair, excitation IRF of every dof
    t_k = np.linspace(0.0, IRF_T_END, BEMIO_IRF_NT)
    k_all = radiation_irf(w, b_all.reshape(36, -1).T, t_k).T.reshape(6, 6, len(t_k))
    w_k, _ = fine_damping(w, b_all[4, 4])
    t_ex = np.linspace(-EXCITATION_T_END, EXCITATION_T_END, BEMIO_EX_NT)
    nb = x_all.shape[1]
    f_all = excitation_irf(w, x_all.reshape(6 * nb, -1).T, t_ex).T.reshape(6, nb, len(t_ex))  # (i, beta, t)

    # state-space realisations of each non-zero kernel, padded to the largest order
    fits = {}
    for i in range(6):
        for j in range(6):
            if np.max(np.abs(k_all[i, j])) > 1e-6 * np.max(np.abs(k_all)):
                try:
                    fits[i, j] = fit_state_space(t_k, k_all[i, j])
                except ValueError:
                    fits[i, j] = None
    order_max = max([s.order for s in fits.values() if s is not None] + [1])
    base = hst.get("base")
    nb_bodies = 1 if base is None else 2

    def cols(v):  # body1's 6 x 6 blocks in the 6 x (6 nb_bodies) rows of a multi-body file
        v = np.asarray(v)
        out = np.zeros(v.shape[:1] + (6 * nb_bodies,) + v.shape[2:], v.dtype)
        out[:, :6] = v
        return out

    with h5py.File(path, "w") as f:
        put_text(f, "bem_data/code", "CAPYTAINE")
        write_simulation_parameters(f, g=g, rho=rho, omega=w, water_depth=info["water_depth"], directions=dirs)
        write_body_properties(f, 1, str(info["meta"].get("device", "flap")), hst["cb"], [0.0, 0.0, info["cog_z"]],
                              hst["disp_vol"])
        c = "body1/hydro_coeffs/"
        put_dataset(f, c + "linear_restoring_stiffness", np.asarray(hst["C6"]) / (rho * g),
             "Hydrostatic stiffness matrix (normalized by rho*g)", "N/m")
        put_dataset(f, c + "added_mass/inf_freq", cols(a_inf / rho), "Infinite frequency added mass (normalized by rho)", "kg")
        put_dataset(f, c + "added_mass/all", cols(a_all / rho), "Added mass (normalized by rho)", "kg")
        put_dataset(f, c + "radiation_damping/all", cols(b_all / (rho * w)), "Radiation damping (normalized by rho*w)", "N-s/m")
        put_irf(f, c + "radiation_damping/impulse_response_fun/", "K", cols(k_all / rho), t_k, w_k)
        s = c + "radiation_damping/state_space/"
        ss_a = np.zeros((6, 6, order_max, order_max))
        ss_b = np.zeros((6, 6, order_max, 1))
        ss_c = np.zeros((6, 6, 1, order_max))
        ss_k = np.zeros_like(k_all)
        it, r2, conv = np.zeros((3, 6, 6))
        for (i, j), fit in fits.items():
            if fit is None or fit.order == 0:
                continue
            n = fit.order
            ss_a[i, j, :n, :n], ss_b[i, j, :n, :], ss_c[i, j, :, :n] = fit.A, fit.B, fit.C / rho
            ss_k[i, j] = fit.impulse_response(t_k) / rho
            it[i, j], r2[i, j], conv[i, j] = n, fit.r2, 1.0
        put_dataset(f, s + "A/all", cols(ss_a), "State Space A Coefficient")
        put_dataset(f, s + "B/all", cols(ss_b), "State Space B Coefficient")
        put_dataset(f, s + "C/all", cols(ss_c), "State Space C Coefficient")
        put_dataset(f, s + "D/all", cols(np.zeros((6, 6))), "State Space D Coefficient")
        put_dataset(f, s + "K/all", cols(ss_k), "State Space K Coefficient")
        put_dataset(f, s + "it", cols(it), "Order of state space realization")
        put_dataset(f, s + "r2t", cols(r2), "State space curve fitting R**2 value")
        put_dataset(f, s + "conv", cols(conv), "State space conversion status")
        e = c + "excitation/"
        for group, x, label in (("", x_all, "excitation"), ("scattering/", sc_all, "scattering"),
                                ("froude-krylov/", fk_all, "Froude-Krylov")):
            put_excitation(f, e + group, label, x / (rho * g))
        put_irf(f, e + "impulse_response_fun/", "f", f_all / (rho * g), t_ex, np.linspace(w[0], w[-1], 2000))
        if base is not None:
            write_fixed_body(f, 2, base)
        _write_hinge(f, h)
        f.attrs["oswec_ros_hash"] = h.meta.get("hash", "")
        f.attrs["oswec_ros_meta"] = json.dumps(h.meta, default=json_default)
    return path


_HINGE_FIELDS = {  # name: units
    "omega": "rad/s", "added_mass": "kg m^2", "radiation_damping": "N m s/rad", "added_mass_inf": "kg m^2",
    "wave_direction": "rad", "added_mass_surge": "kg m/rad", "radiation_damping_surge": "N s/rad",
    "added_mass_surge_inf": "kg m/rad", "hydrostatic_stiffness": "N m/rad", "inertia_hinge": "kg m^2",
    "water_depth": "m", "rho": "kg/m^3", "g": "m/s^2", "flap_width": "m", "hinge_z": "m", "flap_top_z": "m",
}
_HINGE_COMPLEX = {"excitation": "N m/m", "excitation_surge": "N/m"}
_IRF_FIELDS = {"t": "s", "K": "N m/rad/s", "K_surge": "N/rad/s", "omega_fine": "rad/s", "t_excitation": "s",
               "f_excitation": "N m/(m s)", "f_excitation_surge": "N/(m s)"}


def _write_hinge(f, h: HingeHydro):
    g = f.create_group("hinge")
    g.attrs["description"] = ("1-DOF pitch about the hinge (y axis through (0, 0, hinge_z)), SI units, "
                              "e^{+i w t}; surge = surge force on the flap from pitch motion / waves")
    for name, units in _HINGE_FIELDS.items():
        put_dataset(g, name, getattr(h, name), name.replace("_", " "), units)
    for name, units in _HINGE_COMPLEX.items():
        v = np.asarray(getattr(h, name))
        put_dataset(g, name + "_re", v.real, f"real part of {name} per unit wave amplitude, (omega, direction)", units)
        put_dataset(g, name + "_im", v.imag, f"imaginary part of {name} per unit wave amplitude, (omega, direction)", units)
    if h.irf is not None:
        gi = g.create_group("irf")
        for name, units in _IRF_FIELDS.items():
            put_dataset(gi, name, getattr(h.irf, name), name, units)
        gi.attrs["ogilvie_error_added_mass"] = h.irf.ogilvie_error_added_mass
        gi.attrs["ogilvie_error_damping"] = h.irf.ogilvie_error_damping
        if h.irf.state_space is not None:
            gs = gi.create_group("state_space")
            for k in ("A", "B", "C"):
                put_dataset(gs, k, h.irf.state_space[k])
            for k in ("D", "order", "r2", "stable"):
                gs.attrs[k] = h.irf.state_space[k]


# ------------------------------------------------------------------- read
def read_hinge_h5(path, *, expected_hash: str | None = None) -> HingeHydro:
    """Read the hinge coefficients (``/hinge``) of a database HDF5 file.

    Raises :class:`HydroFileError` if the file is missing, not HDF5, lacks the
    hinge group, has inconsistent array shapes, or (with ``expected_hash``)
    was made for another device/settings.
    """
    path = Path(path)
    with open_h5(path) as f:
        check_hash(f, path, expected_hash, "device")
        kw = {}
        for name in _HINGE_FIELDS:
            v = read_dataset(f, f"hinge/{name}", path)
            kw[name] = float(v) if np.ndim(v) == 0 else np.asarray(v, float)
        for name in _HINGE_COMPLEX:
            kw[name] = read_dataset(f, f"hinge/{name}_re", path) + 1j * read_dataset(f, f"hinge/{name}_im", path)
        nw, nb = len(kw["omega"]), len(kw["wave_direction"])
        for name in ("added_mass", "radiation_damping", "added_mass_surge", "radiation_damping_surge"):
            if np.shape(kw[name]) != (nw,):
                raise HydroFileError(f"{path}: /hinge/{name} has shape {np.shape(kw[name])}, expected ({nw},)")
        for name in _HINGE_COMPLEX:
            if np.shape(kw[name]) != (nw, nb):
                raise HydroFileError(f"{path}: /hinge/{name} has shape {np.shape(kw[name])}, expected ({nw}, {nb})")
        if not np.all(np.diff(kw["omega"]) > 0):
            raise HydroFileError(f"{path}: /hinge/omega is not strictly increasing")
        irf = None
        if "hinge/irf" in f:
            gi = f["hinge/irf"]
            ikw = {name: np.asarray(read_dataset(f, f"hinge/irf/{name}", path)) for name in _IRF_FIELDS}
            ss = None
            if "state_space" in gi:
                gs = gi["state_space"]
                ss = {k: np.asarray(gs[k][()]) for k in ("A", "B", "C")}
                ss.update({k: gs.attrs[k].item() if hasattr(gs.attrs[k], "item") else gs.attrs[k]
                           for k in ("D", "order", "r2", "stable")})
            irf = HingeIrf(**ikw, ogilvie_error_added_mass=float(gi.attrs["ogilvie_error_added_mass"]),
                           ogilvie_error_damping=float(gi.attrs["ogilvie_error_damping"]), state_space=ss)
        try:
            meta = json.loads(f.attrs.get("oswec_ros_meta", "{}"))
        except (TypeError, ValueError):
            raise HydroFileError(f"{path}: unreadable oswec_ros_meta attribute") from None
    return HingeHydro(**kw, meta=meta, irf=irf)


def read_bemio_h5(path) -> dict:
    """Every dataset of a BEMIO HDF5 file as a nested dict of numpy arrays
    (normalised values, as stored; vectors flattened). Works for files from
    WEC-Sim's BEMIO too."""
    with open_h5(path) as f:
        if "simulation_parameters" not in f or "body1" not in f:
            raise HydroFileError(f"{path}: not a BEMIO file (no /simulation_parameters or /body1)")
        out: dict = {}

        def visit(name, obj):
            import h5py

            if isinstance(obj, h5py.Dataset):
                v = obj[()]
                if isinstance(v, bytes):
                    v = v.decode()
                elif isinstance(v, np.ndarray) and v.ndim == 2 and 1 in v.shape and name.split("/")[-1] in (
                        "T", "w", "t", "wave_dir", "cg", "cb"):
                    v = v.ravel()
                elif isinstance(v, np.ndarray) and v.shape == (1, 1):
                    v = v.item()
                d = out
                parts = name.split("/")
                for p in parts[:-1]:
                    d = d.setdefault(p, {})
                d[parts[-1]] = v

        f.visititems(visit)
    return out


def hinge_from_bemio(path, hinge_z: float, *, cog_z: float | None = None) -> dict:
    """Hinge pitch coefficients of body1 of any BEMIO file, moved from the body
    origin (centre of gravity) to the hinge by the lever rule
    ``A_h = A55 + 2 d A15 + d^2 A11`` (same for B), ``X_h = X5 + d X1``,
    d = z_cg - z_hinge. SI units, e^{+i w t}."""
    b = read_bemio_h5(path)
    sp, hc = b["simulation_parameters"], b["body1"]["hydro_coeffs"]
    rho, g = float(sp["rho"]), float(sp["g"])
    w = np.asarray(sp["w"], float)
    zg = float(np.ravel(b["body1"]["properties"]["cg"])[2]) if cog_z is None else cog_z
    d = zg - hinge_z
    a, bb = hc["added_mass"]["all"] * rho, hc["radiation_damping"]["all"] * rho * w
    x = (hc["excitation"]["re"] + 1j * hc["excitation"]["im"]) * rho * g

    def lever(m):
        return m[4, 4] + d * (m[0, 4] + m[4, 0]) + d * d * m[0, 0]

    return {"omega": w, "added_mass": lever(a), "radiation_damping": lever(bb),
            "added_mass_inf": lever(hc["added_mass"]["inf_freq"] * rho),
            "excitation": (x[4] + d * x[0]).T, "lever_m": d}


# ---------------------------------------------------------------- NetCDF
def write_netcdf(path, ds) -> Path:
    """Capytaine NetCDF (complex values split on a ``complex`` dimension)."""
    from capytaine.io.xarray import export_dataset

    path = Path(path)
    export_dataset(str(path), ds, format="netcdf")
    return path


def _merge_complex(ds):
    if "complex" not in ds.coords:
        return ds
    ds = ds.copy()
    for var in list(ds.data_vars):
        if "complex" in ds[var].dims:
            da = ds[var]
            ds[var] = da.sel(complex="re", drop=True) + 1j * da.sel(complex="im", drop=True)
    return ds.drop_vars("complex")


def read_netcdf(path, *, expected_hash: str | None = None):
    """Read a database NetCDF back: ``(HingeHydro, dataset)``."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise HydroFileError(f"{path}: no such NetCDF file")
    try:
        with xr.open_dataset(path) as raw:
            ds = _merge_complex(raw.load())
    except (OSError, ValueError) as e:
        raise HydroFileError(f"{path}: not a readable NetCDF file (corrupt?): {e}") from None
    for coord in ("radiating_dof", "influenced_dof"):
        if coord in ds.coords:
            ds = ds.assign_coords({coord: [str(v) for v in ds[coord].values]})
    if "oswec_ros" not in ds.attrs:
        raise HydroFileError(f"{path}: no 'oswec_ros' attribute: not a database written by oswec_ros.hydro")
    for var in ("added_mass", "radiation_damping", "excitation_force"):
        if var not in ds:
            raise HydroFileError(f"{path}: missing variable {var!r}")
    if HINGE_DOF not in list(ds.radiating_dof.values):
        raise HydroFileError(f"{path}: no {HINGE_DOF!r} dof")
    stored = json.loads(ds.attrs["oswec_ros"]).get("meta", {}).get("hash")
    if expected_hash is not None and stored != expected_hash:
        raise HydroFileError(f"{path}: database hash {stored!r} does not match the device ({expected_hash!r})")
    return hinge_from_dataset(ds), ds
