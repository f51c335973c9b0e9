"""SWAN TABLE output (written with the HEADER option) as tidy chunks."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np
import pandas as pd

from .chunks import DEFAULT_CHUNK, HindcastError, check_text_file, require_complete, text_chunks
from .tidy import tidy


# SWAN TABLE output quantities -> tidy columns (SWAN user manual, BLOCK/TABLE keywords)
SWAN_NAMES = {"xp": "x", "yp": "y", "hsig": "hs", "hswell": None, "dir": "direction",
              "rtpeak": "tp", "tpsmoo": "tp", "tm01": "tm", "tm_10": "te", "depth": "depth",
              "time": "time"}
SWAN_EXCEPTION = -9.0  # SWAN writes exception values (dry or undefined points) as <= -9


def _swan_header(path: Path) -> tuple[list[str], list[str], int]:
    """Column names, units and number of header lines of a SWAN TABLE file."""
    names, units, n = [], [], 0
    with open(path, errors="replace") as f:
        for line in f:
            if not line.startswith("%"):
                break
            n += 1
            tokens = line[1:].split()
            if tokens and tokens[0].startswith("["):
                units = tokens
            elif tokens and tokens[0].lower() in SWAN_NAMES:
                names = tokens
    if not names:
        raise HindcastError(f"{path}: no SWAN TABLE header (a '%' line naming Xp, Yp, Hsig, ...); "
                            "write the table with the HEADER option")
    return names, units, n


def read_swan(path, *, chunk_size: int = DEFAULT_CHUNK, depth: float | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """SWAN TABLE output (HEADER option). Xp/Yp are lon/lat when their unit is
    [degr] (spherical runs), else cartesian x/y [m]. Exception values become NaN.
    ``depth`` [m] fills a missing Depth column."""
    path = check_text_file(path)
    names, units, n_header = _swan_header(path)
    spherical = len(units) > 0 and units[0].strip("[]").lower().startswith("deg")
    dtype = {c: (str if c.lower() == "time" else float) for c in names}
    for first, chunk in text_chunks(path, n_header, sep=r"\s+", comment="%", header=None,
                                    names=names, dtype=dtype, chunksize=chunk_size):
        require_complete(path, chunk, first)
        cols = {}
        for name in names:
            key = SWAN_NAMES.get(name.lower())
            if key is None:
                continue
            v = chunk[name]
            if key == "time":
                cols["time"] = pd.to_datetime(v, format="%Y%m%d.%H%M%S").to_numpy()
                continue
            v = v.to_numpy(float)
            cols[key] = np.where(v <= SWAN_EXCEPTION, np.nan, v)
        if spherical:
            cols["lon"], cols["lat"] = cols.pop("x"), cols.pop("y")
        cols.setdefault("depth", np.nan if depth is None else depth)
        yield tidy(len(chunk), "swan", **cols)
