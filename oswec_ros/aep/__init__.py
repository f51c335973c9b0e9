"""Power matrices and annual energy per port (IEC TS 62600-100), design sweeps, on Dask.

``matrices`` -> bins, occurrence / flux / capture width / power matrices, MAEP;
``engine`` -> the Dask engine (local cluster or existing scheduler, chunks, resume);
``settings`` -> the runs' and bins' settings, the widths and dampings of a sweep;
``runs`` -> one time-domain run per bin, seed and design, as a worker computes it;
``sweep`` -> the runs planned over the occupied bins and designs, on the engine;
``dataset`` -> the runs assembled into one Dataset, the best designs;
``report`` -> NetCDF, CSV tables and PNG heat maps (``oswec aep`` prints the summary).
"""

from .engine import SCHEDULER_ENV, ChunkStore, Engine, EngineError, EngineStats, Task
from .matrices import (HOURS_PER_YEAR, AepError, Bins, SeaStateRecords, annual_energy,
                       annual_energy_uncertainty, mean_power_matrix, occurrence_matrix, port_records,
                       seed_statistics)
from .runs import DesignModel, bin_wave, within_band
from .settings import OPTIMAL, AepSettings, parse_dampings, parse_widths
from .sweep import SweepResult, run_sweep, study_flap_hydro

__all__ = ["SCHEDULER_ENV", "Task", "ChunkStore", "Engine", "EngineError", "EngineStats", "HOURS_PER_YEAR",
           "AepError", "Bins", "SeaStateRecords", "annual_energy", "annual_energy_uncertainty",
           "mean_power_matrix", "occurrence_matrix", "port_records", "seed_statistics", "OPTIMAL",
           "AepSettings", "DesignModel", "SweepResult", "bin_wave", "parse_dampings",
           "parse_widths", "run_sweep", "study_flap_hydro", "within_band"]
