"""Readers of wave hindcasts and measurements into one tidy table, chunk by chunk.

Every reader is a generator of pandas DataFrames with the columns of
:data:`COLUMNS` (:mod:`oswec_ros.site.tidy`), chunks of at most ``chunk_size``
records (:mod:`oswec_ros.site.chunks`). One module per format: SWAN
(:mod:`~oswec_ros.site.swan`), NDBC (:mod:`~oswec_ros.site.ndbc`), WPTO
(:mod:`~oswec_ros.site.wpto`), generic CSV and CF NetCDF
(:mod:`~oswec_ros.site.generic`); this module picks the reader of a file and
re-exports them all (the names imported from here).
"""

from __future__ import annotations

from typing import Callable, Iterator

import pandas as pd

from .chunks import DEFAULT_CHUNK, HindcastError, check_file
from .generic import CF_NAMES, CSV_ALIASES, read_csv, read_netcdf
from .ndbc import NDBC_MISSING, read_ndbc
from .swan import SWAN_EXCEPTION, SWAN_NAMES, read_swan
from .tidy import COLUMNS, NUMERIC, tidy
from .wpto import WPTO_NAMES, read_wpto

__all__ = ["READERS", "guess_format", "iter_hindcast", "read_hindcast", "DEFAULT_CHUNK", "HindcastError",
           "COLUMNS", "NUMERIC", "tidy", "SWAN_NAMES", "SWAN_EXCEPTION", "read_swan", "NDBC_MISSING",
           "read_ndbc", "WPTO_NAMES", "read_wpto", "CSV_ALIASES", "read_csv", "CF_NAMES", "read_netcdf"]


READERS: dict[str, Callable[..., Iterator[pd.DataFrame]]] = {
    "swan": read_swan, "ndbc": read_ndbc, "wpto": read_wpto, "csv": read_csv, "netcdf": read_netcdf,
}


def guess_format(path) -> str:
    """Format from the file name and first line: netcdf, wpto, ndbc, swan or csv."""
    path = check_file(path)
    if path.suffix.lower() in (".nc", ".nc4", ".cdf"):
        return "netcdf"
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:3] == b"CDF" or head == b"\x89HDF":
        return "netcdf"
    with open(path, errors="replace") as f:
        first = f.readline()
    if first.startswith("%"):
        return "swan"
    if first.startswith("#YY") or first.startswith("YYYY"):
        return "ndbc"
    if first.startswith("time_index") and "significant_wave_height_" in first:
        return "wpto"
    return "csv"


def iter_hindcast(path, fmt: str | None = None, **kwargs) -> Iterator[pd.DataFrame]:
    """Tidy chunks of a hindcast file; ``fmt`` one of :data:`READERS` or None (guess)."""
    fmt = fmt or guess_format(path)
    if fmt not in READERS:
        raise HindcastError(f"unknown hindcast format {fmt!r}; known: {', '.join(READERS)}")
    return READERS[fmt](path, **kwargs)


def read_hindcast(path, fmt: str | None = None, **kwargs) -> pd.DataFrame:
    """The whole hindcast as one tidy table (small files; big ones: iterate)."""
    chunks = list(iter_hindcast(path, fmt, **kwargs))
    if len(chunks) == 1:
        return chunks[0]
    frame = pd.concat(chunks, ignore_index=True)
    return frame.astype({"source": "category", "point_id": "category"})
