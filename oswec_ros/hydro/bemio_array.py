"""Array database files: WEC-Sim BEMIO HDF5 with N flaps in the body-to-body layout, and the /array group.

Bodies in WEC-Sim's order for an array of the OSWEC example: flap i is ``body<2i-1>`` and its
fixed base ``body<2i>`` (1-based; without bases flap i is ``body<i>``), so one flap gives the
single-flap file's bodies. Each flap's ``hydro_coeffs`` rows are its 6 rigid dofs (about its
centre of gravity) and the columns every body's dofs (6 x 6 n_bodies: WEC-Sim's ``b2b``
layout); a base radiates nothing (zero columns) and has zero coefficients of its own.
Normalisation, units and phases as :mod:`.bemio`. No state-space fit is stored
(BEMIO recomputes it when asked; the time domain here uses the impulse responses).

``/array/...``: the :class:`~oswec_ros.hydro.coefficients.ArrayHydro` in SI units (``units`` attribute on
every dataset), which the cache reads back; root attributes ``oswec_ros_hash`` / ``oswec_ros_meta``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .adapter import EXCITATION_T_END, IRF_T_END
from .bem import RIGID_DOFS, dof_name
from .bemio import BEMIO_EX_NT, BEMIO_IRF_NT
from .coefficients import ArrayHydro
from .h5file import (HydroFileError, check_hash, json_default, open_h5, put_dataset, put_excitation, put_irf, put_text,
                     read_dataset, write_body_properties, write_fixed_body, write_simulation_parameters)
from .irf import excitation_irf, fine_damping, radiation_irf

_FIELDS = {"omega": "rad/s", "wave_direction": "rad", "positions": "m", "added_mass": "kg m^2",
           "radiation_damping": "N m s/rad", "added_mass_inf": "kg m^2", "added_mass_surge": "kg m/rad",
           "radiation_damping_surge": "N s/rad", "added_mass_surge_inf": "kg m/rad",
           "hydrostatic_stiffness": "N m/rad", "inertia_hinge": "kg m^2"}
_COMPLEX = {"excitation": "N m/m", "excitation_surge": "N/m"}
_SCALARS = {"water_depth": "m", "rho": "kg/m^3", "g": "m/s^2", "flap_width": "m", "hinge_z": "m", "flap_top_z": "m"}


def body_numbers(n_flaps: int, with_base: bool) -> tuple[list[int], list[int]]:
    """1-based body numbers of the flaps and of the bases in the file."""
    if not with_base:
        return list(range(1, n_flaps + 1)), []
    return [2 * i + 1 for i in range(n_flaps)], [2 * i + 2 for i in range(n_flaps)]


def _rigid_blocks(ds, var, n, n_bodies, flap_bodies, fin, order):
    """(flap, 6, 6 n_bodies, nw) of ``var`` and its omega = inf values (flap, 6, 6 n_bodies)."""
    out = np.zeros((n, 6, 6 * n_bodies, int(fin.sum())))
    inf = np.zeros((n, 6, 6 * n_bodies))
    for i in range(n):
        rows = [dof_name(i, d) for d in RIGID_DOFS]
        for j, body in enumerate(flap_bodies):
            cols = [dof_name(j, d) for d in RIGID_DOFS]
            v = np.asarray(ds[var].sel(influenced_dof=rows, radiating_dof=cols)
                           .transpose("influenced_dof", "radiating_dof", "omega").values, float)
            c = slice(6 * (body - 1), 6 * body)
            out[i, :, c] = v[:, :, fin][:, :, order]
            if (~fin).any():
                inf[i, :, c] = v[:, :, ~fin][:, :, 0]
    return out, inf


def write_array_bemio_h5(path, ds, ah: ArrayHydro) -> Path:
    """Write the body-to-body BEMIO file of an array dataset (all rigid dofs radiated) and /array."""
    import h5py

    path = Path(path)
    info = json.loads(ds.attrs["oswec_ros"])
    rho, g, n = info["rho"], info["g"], ah.n_flaps
    base = info["hydrostatics"].get("base")
    flap_bodies, base_bodies = body_numbers(n, base is not None)
    n_bodies = len(flap_bodies) + len(base_bodies)
    om = np.asarray(ds.omega.values, float)
    fin = np.isfinite(om)
    order = np.argsort(om[fin])
    w = om[fin][order]
    a_all, a_inf = _rigid_blocks(ds, "added_mass", n, n_bodies, flap_bodies, fin, order)
    b_all, _ = _rigid_blocks(ds, "radiation_damping", n, n_bodies, flap_bodies, fin, order)
    t_k = np.linspace(0.0, IRF_T_END, BEMIO_IRF_NT)
    k_all = radiation_irf(w, b_all.reshape(-1, len(w)).T, t_k).T.reshape(b_all.shape[:3] + (len(t_k),))
    t_ex = np.linspace(-EXCITATION_T_END, EXCITATION_T_END, BEMIO_EX_NT)
    with h5py.File(path, "w") as f:
        put_text(f, "bem_data/code", "CAPYTAINE")
        write_simulation_parameters(f, g=g, rho=rho, omega=w, water_depth=info["water_depth"],
                                    directions=ah.wave_direction)
        for i, body in enumerate(flap_bodies):
            _write_flap_body(f, body, i, ds, info, a_all[i], a_inf[i], b_all[i], k_all[i], w, t_k, t_ex, fin, order)
        for i, body in enumerate(base_bodies):
            x, y = ah.positions[i]
            write_fixed_body(f, body, {"disp_vol": base["disp_vol"], "cb": np.add(base["cb"], [x, y, 0.0]).tolist(),
                                        "origin": np.add(base["origin"], [x, y, 0.0]).tolist()})
        _write_array(f, ah)
        f.attrs["oswec_ros_hash"] = ah.meta.get("hash", "")
        f.attrs["oswec_ros_meta"] = json.dumps(ah.meta, default=json_default)
    return path


def _write_flap_body(f, body, i, ds, info, a_all, a_inf, b_all, k_all, w, t_k, t_ex, fin, order):
    rho, g = info["rho"], info["g"]
    hst = info["hydrostatics"]
    x, y = info["positions"][i]
    c = f"body{body}/hydro_coeffs/"
    write_body_properties(f, body, f"flap{i + 1}", np.add(hst["cb"], [x, y, 0.0]), [x, y, info["cog_z"]], hst["disp_vol"])
    put_dataset(f, c + "linear_restoring_stiffness", np.asarray(hst["C6"]) / (rho * g),
         "Hydrostatic stiffness matrix (normalized by rho*g)", "N/m")
    put_dataset(f, c + "added_mass/inf_freq", a_inf / rho, "Infinite frequency added mass (normalized by rho)", "kg")
    put_dataset(f, c + "added_mass/all", a_all / rho, "Added mass (normalized by rho)", "kg")
    put_dataset(f, c + "radiation_damping/all", b_all / (rho * w), "Radiation damping (normalized by rho*w)", "N-s/m")
    put_irf(f, c + "radiation_damping/impulse_response_fun/", "K", k_all / rho, t_k,
            fine_damping(w, b_all[4, 6 * (body - 1) + 4])[0])
    rows = [dof_name(i, d) for d in RIGID_DOFS]
    e = c + "excitation/"
    for group, var, label in (("", "excitation_force", "excitation"), ("scattering/", "diffraction_force", "scattering"),
                              ("froude-krylov/", "Froude_Krylov_force", "Froude-Krylov")):
        da = ds[var].sel(influenced_dof=rows).transpose("influenced_dof", "wave_direction", "omega")
        xn = np.conj(np.asarray(da.values)[:, :, fin][:, :, order]) / (rho * g)  # e^{+iwt}
        put_excitation(f, e + group, label, xn)
        if not group:
            nb = xn.shape[1]
            fx = excitation_irf(w, (xn * rho * g).reshape(6 * nb, -1).T, t_ex).T.reshape(6, nb, len(t_ex))
    put_irf(f, e + "impulse_response_fun/", "f", fx / (rho * g), t_ex, np.linspace(w[0], w[-1], 2000))


def _write_array(f, ah: ArrayHydro):
    g = f.create_group("array")
    g.attrs["description"] = ("N flaps, each pitching about its own hinge; [w, i, j] = on flap i from flap j; "
                              "excitation [w, direction, flap]; SI units, e^{+i w t}")
    for name, units in {**_FIELDS, **_SCALARS}.items():
        put_dataset(g, name, getattr(ah, name), name.replace("_", " "), units)
    for name, units in _COMPLEX.items():
        v = np.asarray(getattr(ah, name))
        put_dataset(g, name + "_re", v.real, f"real part of {name} per unit wave amplitude", units)
        put_dataset(g, name + "_im", v.imag, f"imaginary part of {name} per unit wave amplitude", units)


def read_array_h5(path, *, expected_hash: str | None = None) -> ArrayHydro:
    """The :class:`ArrayHydro` of an array database file (``/array``); :class:`HydroFileError` when the
    file is missing, corrupt, lacks the group, or (with ``expected_hash``) was made for another array."""
    path = Path(path)
    with open_h5(path) as f:
        check_hash(f, path, expected_hash, "array")
        kw = {name: np.asarray(read_dataset(f, f"array/{name}", path), float) for name in _FIELDS}
        kw.update({name: float(read_dataset(f, f"array/{name}", path)) for name in _SCALARS})
        for name in _COMPLEX:
            kw[name] = read_dataset(f, f"array/{name}_re", path) + 1j * read_dataset(f, f"array/{name}_im", path)
        meta = json.loads(f.attrs.get("oswec_ros_meta", "{}"))
    n, nw = len(kw["positions"]), len(kw["omega"])
    if kw["added_mass"].shape != (nw, n, n) or kw["excitation"].shape[::2] != (nw, n):
        raise HydroFileError(f"{path}: /array has inconsistent shapes (added_mass {kw['added_mass'].shape}, "
                             f"{n} flaps, {nw} frequencies)")
    return ArrayHydro(**kw, meta=meta)
