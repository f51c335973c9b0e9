"""HDF5 primitives of the hydro database files (:mod:`.bemio`, :mod:`.bemio_array`).

Datasets with ``description`` and ``units`` attributes, MATLAB's shapes (BEMIO is read by MATLAB,
which reverses dimension order), BEMIO's body groups (properties, the normalised excitation, impulse
responses, a fixed body), and reading with one clear :class:`HydroFileError` per fault.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class HydroFileError(ValueError):
    """A hydro database file is missing, corrupt, or does not match the device."""


def json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    return str(o)


def put_dataset(f, path, values, description="", units=""):
    dset = f.create_dataset(path, data=np.asarray(values))
    dset.attrs["description"] = description
    dset.attrs["units"] = units
    return dset


def matlab_column(v):
    """MATLAB row vector (1 x n) as h5py sees it: shape (n, 1)."""
    return np.asarray(v, float).reshape(-1, 1)


def matlab_scalar(v):
    return np.asarray([[v]], float)


def put_text(f, path, text):
    f.create_dataset(path, data=np.bytes_(text))


def write_body_properties(f, number: int, name: str, cb, cg, disp_vol: float,
                          cg_description: str = "Center of gravity") -> None:
    """``body<number>/properties``: a 6-dof body's name, number, centres of buoyancy and gravity [m],
    displaced volume [m^3] and its global dofs 6 number - 5 .. 6 number."""
    p = f"body{number}/properties/"
    put_text(f, p + "name", name)
    put_dataset(f, p + "body_number", matlab_scalar(number), "Number of rigid body from the BEM simulation")
    put_dataset(f, p + "cb", matlab_column(cb), "Center of buoyancy", "m")
    put_dataset(f, p + "cg", matlab_column(cg), cg_description, "m")
    put_dataset(f, p + "disp_vol", matlab_scalar(disp_vol), "Displaced volume", "m^3")
    put_dataset(f, p + "dof", matlab_scalar(6), "Degrees of freedom")
    put_dataset(f, p + "dof_start", matlab_scalar(6 * number - 5), "Degrees of freedom")
    put_dataset(f, p + "dof_end", matlab_scalar(6 * number), "Degrees of freedom")


def put_excitation(f, path: str, label: str, xn) -> None:
    """re, im, mag and phase of a force already normalised by rho g (``label``: its name in the descriptions)."""
    put_dataset(f, path + "re", xn.real, f"Real component of {label} force (normalized by rho*g)", "N")
    put_dataset(f, path + "im", xn.imag, f"Imaginary component of {label} force (normalized by rho*g)", "N")
    put_dataset(f, path + "mag", np.abs(xn), f"Magnitude of {label} force (normalized by rho*g)", "N")
    put_dataset(f, path + "phase", np.angle(xn), f"Phase angle of {label} force", "rad")


def put_irf(f, path: str, name: str, values, t, w) -> None:
    """An impulse response ``path + name`` with its time [s] and frequency [rad/s] vectors."""
    put_dataset(f, path + name, values, "Impulse response function")
    put_dataset(f, path + "t", matlab_column(t), "Time vector for the impulse resonse function", "s")
    put_dataset(f, path + "w", matlab_column(w), "Interpolated frequencies used to compute the impulse response function",
                "rad/s")


def write_simulation_parameters(f, *, g: float, rho: float, omega, water_depth: float, directions) -> None:
    """BEMIO's ``simulation_parameters`` group: g [m/s^2], rho [kg/m^3], periods [s] and frequencies
    [rad/s] of ``omega``, water depth [m], wave directions (given in rad, stored in degrees)."""
    put_dataset(f, "simulation_parameters/scaled", matlab_scalar(0))
    put_dataset(f, "simulation_parameters/g", matlab_scalar(g), "Gravitational acceleration", "m/s^2")
    put_dataset(f, "simulation_parameters/rho", matlab_scalar(rho), "Water density", "kg/m^3")
    put_dataset(f, "simulation_parameters/T", matlab_column(2 * np.pi / omega), "Wave periods", "s")
    put_dataset(f, "simulation_parameters/w", matlab_column(omega), "Wave frequencies", "rad/s")
    put_dataset(f, "simulation_parameters/water_depth", matlab_scalar(water_depth), "Water depth", "m")
    put_dataset(f, "simulation_parameters/wave_dir", matlab_column(np.degrees(directions)), "Wave direction", "deg")


#: datasets of a body's hydro_coeffs that are time or frequency vectors, not coefficients
_AXES = ("impulse_response_fun/t", "impulse_response_fun/w")


def write_fixed_body(f, number: int, props: dict):
    """A body that does not move and has no hydro data of its own (the base): its
    geometry (``props``: disp_vol, cb, origin), and body1's hydro_coeffs datasets with
    the same shapes and attributes, all zero (the time and frequency vectors copied).

    The BEM keeps the base fixed: it radiates nothing, and the wave force on it (a
    foundation load) is not computed; WEC-Sim fixes this body to the seabed, so no
    coefficient of it enters the flap's motion."""
    import h5py

    name = f"body{number}"
    write_body_properties(f, number, "base", props["cb"], props["origin"], props["disp_vol"],
                          "Center of gravity (body origin: fixed, on the seabed)")

    def copy(key, obj):
        if isinstance(obj, h5py.Dataset):
            values = obj[()] if key.endswith(_AXES) else np.zeros(obj.shape, obj.dtype)
            put_dataset(f, f"{name}/hydro_coeffs/{key}", values, obj.attrs["description"], obj.attrs["units"])

    f["body1/hydro_coeffs"].visititems(copy)


def open_h5(path):
    import h5py

    path = Path(path)
    if not path.is_file():
        raise HydroFileError(f"{path}: no such hydro database file")
    try:
        return h5py.File(path, "r")
    except OSError as e:
        raise HydroFileError(f"{path}: not a readable HDF5 file (corrupt or truncated?): {e}") from None


def read_dataset(f, key, path):
    try:
        return f[key][()]
    except KeyError:
        raise HydroFileError(f"{path}: missing dataset /{key} (not a database written by oswec_ros.hydro?)") from None


def check_hash(f, path, expected_hash: str | None, made_for: str) -> None:
    """:class:`HydroFileError` unless the file's ``oswec_ros_hash`` is ``expected_hash`` (None: any)."""
    stored = f.attrs.get("oswec_ros_hash", None)
    stored = stored.decode() if isinstance(stored, bytes) else stored
    if expected_hash is not None and stored != expected_hash:
        raise HydroFileError(f"{path}: database hash {stored!r} does not match the {made_for} ({expected_hash!r}): "
                             "made for other geometry or settings")
