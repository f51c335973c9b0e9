"""Power matrices and annual energy per port (IEC TS 62600-100), design sweeps, on Dask.

``matrices`` -> bins, occurrence / flux / capture width / power matrices, MAEP;
``engine`` -> the Dask engine (local cluster or existing scheduler, chunks, resume);
``sweep`` -> time-domain runs per bin and design, assembled into one Dataset;
``report`` -> NetCDF, CSV tables, PNG heat maps and the printed summary.
"""

from .engine import SCHEDULER_ENV, ChunkStore, Engine, EngineError, EngineStats, Task
from .matrices import (HOURS_PER_YEAR, AepError, Bins, SeaStateRecords, annual_energy,
                       annual_energy_uncertainty, mean_power_matrix, occurrence_matrix, port_records,
                       seed_statistics)
from .sweep import (OPTIMAL, AepSettings, DesignModel, SweepResult, parse_dampings,
                    parse_widths, run_sweep, study_flap_hydro)

__all__ = ["SCHEDULER_ENV", "Task", "ChunkStore", "Engine", "EngineError", "EngineStats", "HOURS_PER_YEAR",
           "AepError", "Bins", "SeaStateRecords", "annual_energy", "annual_energy_uncertainty",
           "mean_power_matrix", "occurrence_matrix", "port_records", "seed_statistics", "OPTIMAL",
           "AepSettings", "DesignModel", "SweepResult", "parse_dampings",
           "parse_widths", "run_sweep", "study_flap_hydro"]
