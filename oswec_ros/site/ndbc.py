"""NDBC standard meteorological files (realtime and historical layouts) as tidy chunks."""

from __future__ import annotations

from typing import Iterator

import numpy as np
import pandas as pd

from .chunks import DEFAULT_CHUNK, HindcastError, check_text_file, text_chunks
from .tidy import tidy


# NDBC stdmet missing markers: "MM" (realtime files) and 99/999 (historical files)
NDBC_MISSING = {"WVHT": [99.0], "DPD": [99.0], "APD": [99.0], "MWD": [999.0]}


def read_ndbc(path, *, chunk_size: int = DEFAULT_CHUNK, lon: float | None = None,
              lat: float | None = None, depth: float | None = None, point_id: str | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """An NDBC standard meteorological file (realtime or historical layout).

    WVHT -> hs, DPD -> tp, APD -> tm, MWD -> direction; 'MM' and 99/999 are
    missing. The file has no position: give ``lon``, ``lat``, ``depth`` and
    ``point_id`` (the station) from the station's metadata.
    """
    path = check_text_file(path)
    with open(path, errors="replace") as f:
        header = f.readline().lstrip("#").split()
        second = f.readline()
    if "WVHT" not in header:
        raise HindcastError(f"{path}: not an NDBC stdmet file (no WVHT column in the first line)")
    n_header = 2 if second.startswith("#") else 1
    year = "YY" if "YY" in header else "YYYY"
    minute = ["mm"] if "mm" in header else []
    use = [year, "MM", "DD", "hh", *minute, "WVHT", "DPD", "APD", "MWD"]
    for first, chunk in text_chunks(path, n_header, sep=r"\s+", header=None, names=header,
                                    skiprows=n_header, usecols=use, na_values=["MM"],
                                    dtype={c: float for c in use}, chunksize=chunk_size):
        for col, bad in NDBC_MISSING.items():
            chunk[col] = chunk[col].where(~chunk[col].isin(bad))
        stamp = chunk[[year, "MM", "DD", "hh", *minute]]
        if stamp.isna().to_numpy().any():
            i = int(np.flatnonzero(stamp.isna().to_numpy().any(axis=1))[0])
            raise HindcastError(f"{path}: line {first + i}: incomplete date/time (truncated file?)")
        years = stamp[year].to_numpy(int)
        years = np.where(years < 100, years + 1900, years)  # two-digit years of pre-1999 files
        time = pd.to_datetime(dict(year=years, month=stamp["MM"], day=stamp["DD"], hour=stamp["hh"],
                                   minute=stamp[minute[0]] if minute else 0))
        yield tidy(len(chunk), "ndbc", point_id=point_id or path.stem, time=time.to_numpy(),
                   lon=lon, lat=lat, depth=depth, hs=chunk["WVHT"], tp=chunk["DPD"],
                   tm=chunk["APD"], direction=chunk["MWD"])
