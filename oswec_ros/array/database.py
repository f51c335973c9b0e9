"""The array hydro database cache: :func:`get_array_hydro` (array -> :class:`ArrayHydro`).

Keyed like the single flap's (:func:`oswec_ros.hydro.database.cache_key`: geometry, mass,
hydro settings, depth, capytaine, format) plus the flap positions and :data:`FORMAT_VERSION`;
files ``<cache_dir>/<name>-<hash16>.h5`` (BEMIO body-to-body + ``/array``,
:mod:`oswec_ros.array.bemio`) and ``.nc`` (the Capytaine dataset), in the same cache folder.

One flap at the origin is today's single flap: its database is the single flap's
(:func:`oswec_ros.hydro.get_hydro`, shipped or cached) wrapped by :meth:`ArrayHydro.from_hinge`.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..hydro.bemio import HydroFileError, write_netcdf
from ..hydro.database import cache_key, default_cache_dir, get_hydro
from ..progress import Progress
from .bem import array_from_dataset, run_array_bem
from .bemio import read_array_h5, write_array_bemio_h5
from .coefficients import ArrayHydro
from .layout import FlapArray

#: bump when a change of this package changes the numbers of an array database
FORMAT_VERSION = 1


def array_cache_key(array: FlapArray) -> tuple[str, dict]:
    """``(sha256 hex, payload)``: the design's single-flap key payload and the flap positions [m]."""
    _, single = cache_key(array.device)
    payload = {"array_format_version": FORMAT_VERSION, "design": single,
               "positions": np.round(np.asarray(array.positions, float), 9).tolist()}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest(), payload


def array_cache_paths(array: FlapArray, cache_dir=None) -> tuple[str, Path, Path]:
    key, _ = array_cache_key(array)
    root = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    stem = f"{array.name}-{key[:16]}"
    return key, root / f"{stem}.h5", root / f"{stem}.nc"


def is_single_flap(array: FlapArray) -> bool:
    """One flap at the origin: the single-flap database serves it."""
    return array.n_flaps == 1 and not np.any(array.positions)


def with_array_attrs(ds, array: FlapArray, hst: dict, meta: dict | None = None):
    """``ds`` with the JSON attributes :func:`oswec_ros.array.bem.array_from_dataset` reads (design,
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
    h5_path.parent.mkdir(parents=True, exist_ok=True)
    tag = f".{os.getpid()}.{time.monotonic_ns()}.tmp"  # two processes may build the same entry
    tmp_h5, tmp_nc = h5_path.with_name(h5_path.name + tag), nc_path.with_name(nc_path.name + tag)
    write_array_bemio_h5(tmp_h5, ds, ah)
    write_netcdf(tmp_nc, ds)
    os.replace(tmp_nc, nc_path)
    os.replace(tmp_h5, h5_path)  # last: its presence marks a complete entry
    return replace(ah, meta={**ah.meta, "cache_hit": False, "time_total_s": time.perf_counter() - t0})
