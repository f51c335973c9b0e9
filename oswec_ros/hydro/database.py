"""The hydro database cache: key, paths, build (BEM sweep), :func:`get_hydro`.

Public entry point: :func:`get_hydro`. It hashes everything that changes the
result (:func:`cache_key`), returns the cached database when there is one
(reading only the HDF5 file, no capytaine import: well under a second) and
otherwise runs the BEM sweep, post-processes it and writes

- ``<cache_dir>/<name>-<hash16>.h5``: WEC-Sim BEMIO layout + the hinge group
  (see :mod:`oswec_ros.hydro.bemio`);
- ``<cache_dir>/<name>-<hash16>.nc``: the Capytaine dataset (NetCDF).

Cache directory: the ``cache_dir`` argument, else ``$OSWEC_HYDRO_CACHE``,
else ``~/.cache/oswec_ros/hydro``.

An array (:func:`get_array_hydro`, a :class:`~oswec_ros.array.layout.FlapArray` -> :class:`ArrayHydro`):
keyed like the single flap plus the flap positions and :data:`ARRAY_FORMAT_VERSION`; files
``<name>-<hash16>.h5`` (BEMIO body-to-body + ``/array``, :mod:`oswec_ros.hydro.bemio_array`) and
``.nc`` in the same folder. One flap at the origin is the single flap: its database is the single
flap's (shipped or cached) wrapped by :meth:`ArrayHydro.from_hinge`.

Phase convention: the capytaine dataset is ``e^{-i w t}``; everything built
here (HingeHydro, BEMIO file) is ``e^{+i w t}`` (WAMIT / WEC-Sim): complex
excitation is conjugated once, in :func:`oswec_ros.hydro.adapter.hinge_from_dataset`.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np

from ..array.layout import FlapArray
from ..progress import Progress
from .adapter import array_from_dataset, hinge_from_dataset
from .bem import GF_SETTINGS, run_array_bem, run_bem
from .bemio import read_hinge_h5, write_bemio_h5, write_netcdf
from .bemio_array import read_array_h5, write_array_bemio_h5
from .coefficients import ArrayHydro, HingeHydro
from .geometry import build_geometry, file_digest
from .h5file import HydroFileError

LOG = logging.getLogger(__name__)

#: bump when a change of this package changes the numbers in the database
FORMAT_VERSION = 2  # 2: NetCDF with inertia_matrix and hydrostatic_stiffness; BEMIO body2 (base)
#: bump when a change of this package changes the numbers of an array database
ARRAY_FORMAT_VERSION = 1

#: the databases of the shipped device files (config/devices/*.yaml), computed with this package:
#: a first run needs no BEM; ``scripts/ship_hydro.py`` rewrites them when a device file changes
SHIPPED_DIR = Path(__file__).with_name("shipped")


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


def shipped_paths(key: str) -> tuple[Path, Path] | None:
    """The shipped database (HDF5, NetCDF) of cache key ``key``, whatever the device's name."""
    found = sorted(SHIPPED_DIR.glob(f"*-{key[:16]}.h5"))
    return (found[0], found[0].with_suffix(".nc")) if found else None


def _read_entry(h5_path: Path, nc_path: Path, key: str, t0: float, source: str) -> HingeHydro | None:
    """A cached or shipped entry, or None (logged) when it cannot be used."""
    try:
        h = read_hinge_h5(h5_path, expected_hash=key)
    except HydroFileError as e:
        LOG.warning("hydro database %s unusable (%s): recomputing", h5_path, e)
        return None
    meta = dict(h.meta)
    meta.update({"cache_hit": True, "source": source, "path": str(h5_path), "netcdf_path": str(nc_path),
                 "time_total_s": time.perf_counter() - t0})
    return replace(h, meta=meta)


def cache_paths(device, cache_dir=None) -> tuple[str, Path, Path]:
    """(key, HDF5 path, NetCDF path) of the device's entry in ``cache_dir`` (default: :func:`default_cache_dir`)."""
    return _entry_paths(device.name, cache_key(device)[0], cache_dir)


def _entry_paths(name: str, key: str, cache_dir) -> tuple[str, Path, Path]:
    root = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    stem = f"{name}-{key[:16]}"
    return key, root / f"{stem}.h5", root / f"{stem}.nc"


def _write_entry(h5_path: Path, nc_path: Path, write_h5, ds) -> None:
    """The entry's two files, each written to a unique temporary name first (two processes may build
    the same entry) and moved in place, the HDF5 file last: its presence marks a complete entry."""
    h5_path.parent.mkdir(parents=True, exist_ok=True)
    tag = f".{os.getpid()}.{time.monotonic_ns()}.tmp"
    tmp_h5, tmp_nc = h5_path.with_name(h5_path.name + tag), nc_path.with_name(nc_path.name + tag)
    write_h5(tmp_h5)
    write_netcdf(tmp_nc, ds)
    os.replace(tmp_nc, nc_path)
    os.replace(tmp_h5, h5_path)


# -------------------------------------------------------------- building
def build_dataset(device, *, progress: Progress | None = None, geometry=None):
    """Run the BEM and attach to its dataset what the readers need (JSON attrs)."""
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
    ``cache_hit``, ``source`` (cache, shipped or bem) and the natural period. The user's cache
    comes first, then the databases shipped for the device files (:data:`SHIPPED_DIR`), then
    a BEM run into the cache. ``progress`` (:mod:`oswec_ros.progress`): the BEM's.
    """
    t0 = time.perf_counter()
    key, h5_path, nc_path = cache_paths(device, cache_dir)
    if not force:
        entries = [(h5_path, nc_path, "cache")]
        if (shipped := shipped_paths(key)) is not None:
            entries.append((*shipped, "shipped"))
        for path, nc, source in entries:
            if path.is_file() and (h := _read_entry(path, nc, key, t0, source)) is not None:
                return h

    ds = build_dataset(device, progress=progress)
    h = hinge_from_dataset(ds)
    meta = dict(h.meta)
    meta.update({"path": str(h5_path), "netcdf_path": str(nc_path)})
    h = replace(h, meta=meta)
    _write_entry(h5_path, nc_path, lambda path: write_bemio_h5(path, ds, h), ds)
    meta["cache_hit"], meta["source"] = False, "bem"
    meta["time_total_s"] = time.perf_counter() - t0
    return replace(h, meta=meta)


# ------------------------------------------------------------------ arrays
def array_cache_key(array: FlapArray) -> tuple[str, dict]:
    """``(sha256 hex, payload)``: the design's single-flap key payload and the flap positions [m]."""
    _, single = cache_key(array.device)
    payload = {"array_format_version": ARRAY_FORMAT_VERSION, "design": single,
               "positions": np.round(np.asarray(array.positions, float), 9).tolist()}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest(), payload


def array_cache_paths(array: FlapArray, cache_dir=None) -> tuple[str, Path, Path]:
    """(key, HDF5 path, NetCDF path) of the array's entry, as :func:`cache_paths`."""
    return _entry_paths(array.name, array_cache_key(array)[0], cache_dir)


def is_single_flap(array: FlapArray) -> bool:
    """One flap at the origin: the single-flap database serves it."""
    return array.n_flaps == 1 and not np.any(array.positions)


def with_array_attrs(ds, array: FlapArray, hst: dict, meta: dict | None = None):
    """``ds`` with the JSON attributes :func:`oswec_ros.hydro.adapter.array_from_dataset` reads (design,
    positions, hydrostatics of one flap ``hst``, provenance ``meta``)."""
    device = array.device
    attrs = {"hydrostatics": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in hst.items()},
             "n_flaps": array.n_flaps, "positions": np.asarray(array.positions, float).tolist(),
             "inertia_hinge": device.pitch_inertia_hinge, "mass": device.mass.mass, "cog_z": device.mass.cog_z,
             "water_depth": device.water_depth, "rho": device.hydro.rho, "g": device.hydro.g,
             "flap_width": device.flap.width, "hinge_z": device.hinge_z, "flap_top_z": device.flap.freeboard,
             "meta": meta or {}}
    ds.attrs["oswec_ros"] = json.dumps(attrs)
    return ds


def build_array_dataset(array: FlapArray, *, progress: Progress | None = None):
    """Run the array BEM (every rigid dof and the hinges) and attach what the readers need (JSON attrs)."""
    ds, hst, info = run_array_bem(array, progress=progress)
    key, payload = array_cache_key(array)
    meta = {**info, "hash": key, "array": array.name, "device": array.device.name, "key_payload": payload,
            "phase_convention": "e^{+i w t} (WAMIT / WEC-Sim); the NetCDF dataset keeps capytaine's e^{-i w t}"}
    return with_array_attrs(ds, array, hst, meta)


def get_array_hydro(array: FlapArray, *, cache_dir=None, force: bool = False,
                    progress: Progress | None = None) -> ArrayHydro:
    """Array coefficients from the cache or a fresh multi-body BEM (``meta``: hash, path, cache_hit, timings)."""
    if is_single_flap(array):
        return ArrayHydro.from_hinge(get_hydro(array.device, cache_dir=cache_dir, force=force, progress=progress))
    t0 = time.perf_counter()
    key, h5_path, nc_path = array_cache_paths(array, cache_dir)
    if not force and h5_path.is_file():
        try:
            ah = read_array_h5(h5_path, expected_hash=key)
            return replace(ah, meta={**ah.meta, "cache_hit": True, "path": str(h5_path), "netcdf_path": str(nc_path),
                                     "time_total_s": time.perf_counter() - t0})
        except HydroFileError:
            pass  # unusable entry: recompute it
    ds = build_array_dataset(array, progress=progress)
    ah = array_from_dataset(ds)
    ah = replace(ah, meta={**ah.meta, "path": str(h5_path), "netcdf_path": str(nc_path)})
    _write_entry(h5_path, nc_path, lambda path: write_array_bemio_h5(path, ds, ah), ds)
    return replace(ah, meta={**ah.meta, "cache_hit": False, "time_total_s": time.perf_counter() - t0})
