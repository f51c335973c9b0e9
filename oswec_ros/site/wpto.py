"""WPTO US wave hindcast CSVs (MHKiT's ``request_wpto_point_data`` layout) as tidy chunks."""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import pandas as pd

from .chunks import DEFAULT_CHUNK, HindcastError, check_text_file, text_chunks
from .tidy import tidy


WPTO_NAMES = {"significant_wave_height": "hs", "peak_period": "tp", "energy_period": "te",
              "mean_absolute_period": "tm", "mean_wave_direction": "direction"}


def _wpto_meta(path: Path, meta: Path | None) -> pd.DataFrame:
    meta = Path(meta) if meta else path.with_name(path.stem + "_meta.csv")
    if not meta.is_file():
        raise HindcastError(f"{path}: WPTO meta file {meta} not found (it holds latitude, "
                            "longitude, water_depth); pass it explicitly")
    m = pd.read_csv(meta, index_col=0)
    missing = {"latitude", "longitude", "water_depth"} - set(m.columns)
    if missing:
        raise HindcastError(f"{meta}: missing meta columns {sorted(missing)}")
    return m


def read_wpto(path, *, chunk_size: int = DEFAULT_CHUNK, meta: str | Path | None = None,
              **_) -> Iterator[pd.DataFrame]:
    """A WPTO US wave hindcast CSV (MHKiT's ``request_wpto_point_data`` layout):
    columns ``<quantity>_<i>`` for location i, positions in ``<stem>_meta.csv``."""
    path = check_text_file(path)
    m = _wpto_meta(path, meta)
    header = pd.read_csv(path, nrows=0).columns
    if "time_index" not in header:
        raise HindcastError(f"{path}: not a WPTO CSV (no time_index column)")
    locations = sorted({c.rsplit("_", 1)[1] for c in header if c.rsplit("_", 1)[0] in WPTO_NAMES})
    if not locations:
        raise HindcastError(f"{path}: no WPTO wave columns ({', '.join(WPTO_NAMES)} + _<i>)")
    for i in locations:
        if int(i) not in m.index:
            raise HindcastError(f"{path}: location {i} has no row in the meta file")
    for _, chunk in text_chunks(path, 1, chunksize=max(1, chunk_size // len(locations))):
        time = pd.to_datetime(chunk["time_index"], utc=True).dt.tz_localize(None).to_numpy()
        for i in locations:
            row = m.loc[int(i)]
            cols = {key: chunk[f"{name}_{i}"] for name, key in WPTO_NAMES.items()
                    if f"{name}_{i}" in chunk}
            pid = str(int(row["gid"])) if "gid" in row else f"location {i}"
            yield tidy(len(chunk), "wpto", point_id=pid, time=time, lon=row["longitude"],
                       lat=row["latitude"], depth=row["water_depth"], **cols)
