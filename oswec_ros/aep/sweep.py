"""Design sweeps: flap width x PTO damping over a port's occupied Hm0 x Te bins, on the engine.

Per width, ``hydro_fn(width)`` gives the flap's hydro database once (by default
the study's sizing rule, :func:`oswec_ros.design.flap_device` at the point's
depth, through the cached BEM :func:`oswec_ros.hydro.get_hydro`); with its
radiation kernel it travels to the workers as one :class:`DesignModel`.

Each run (:mod:`oswec_ros.aep.runs`) simulates one seeded sea at a bin centre with one damping.
Every design sees the same wave seeds in a bin (common random numbers: design differences are
not seed noise). The runs' values are assembled into one Dataset (:mod:`oswec_ros.aep.dataset`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import xarray as xr

from ..dynamics import check_time_step
from ..hydro.coefficients import HingeHydro
from ..power import incident_energy_flux
from ..progress import Progress
from .dataset import assemble, best_designs
from .engine import ChunkStore, Engine, EngineStats, Task
from .matrices import AepError, Bins, SeaStateRecords, occurrence_matrix
from .runs import RUN_FIELDS, RUN_FORMAT, DesignModel, bin_wave, design_model, simulate_chunk, warm_up, within_band
from .settings import OPTIMAL, AepSettings, parse_dampings, parse_widths

MIN_FLUX_IN_BAND = 0.5   # a bin whose simulated flux lies mostly outside the hydro band is refused


def study_flap_hydro(records: SeaStateRecords, *, panel_size: float = 1.0, n_omega: int = 30,
                     cache_dir=None, progress: Progress | None = None) -> Callable[[float], HingeHydro]:
    """``hydro_fn(width)``: the study's flap at the point's depth, from the cached BEM.

    Device names and settings are those of ``oswec design`` (:mod:`oswec_ros.design`),
    so its width sweep's cache entries are reused.
    """
    from ..design import flap_device
    from ..hydro import get_hydro

    def hydro_fn(width: float) -> HingeHydro:
        device = flap_device(f"{records.site.lower()}_w{width:g}", round(records.depth, 1), width,
                             rho=records.rho, g=records.g, panel_size=panel_size, n_omega=n_omega)
        return get_hydro(device, cache_dir=cache_dir, progress=progress)

    return hydro_fn


@dataclass(frozen=True)
class Plan:
    """Every run of a sweep: ``index`` (n, 5) into (width, damping, hm0, te, seed) and
    ``values`` (n, 4): Hm0 [m], Tp [s], wave seed, damping [N m s/rad] (NaN: optimal)."""

    index: np.ndarray
    values: np.ndarray


def wave_seeds(occupied: np.ndarray, bins: Bins, settings: AepSettings) -> np.ndarray:
    """(hm0, te, seed) wave seeds of the occupied bins (-1 elsewhere), from the bin centre and run index."""
    seeds = np.full((*occupied.shape, settings.seeds), -1, dtype=np.int64)
    for i, j in zip(*np.nonzero(occupied)):
        for k in range(settings.seeds):
            key = (round(1000 * bins.hm0[i]), round(1000 * bins.te[j]), k)
            seeds[i, j, k] = np.random.SeedSequence(settings.base_seed, spawn_key=key).generate_state(1)[0]
    return seeds


def plan_runs(occupied: np.ndarray, bins: Bins, seeds: np.ndarray, n_widths: int, dampings: list,
              settings: AepSettings) -> Plan:
    tp = bins.te / settings.te_over_tp
    index, values = [], []
    for a in range(n_widths):
        for b, damping in enumerate(dampings):
            c = math.nan if damping == OPTIMAL else damping
            for i, j in zip(*np.nonzero(occupied)):
                for k in range(settings.seeds):
                    index.append((a, b, i, j, k))
                    values.append((bins.hm0[i], tp[j], seeds[i, j, k], c))
    return Plan(np.array(index, dtype=np.int64).reshape(-1, 5), np.array(values, dtype=float).reshape(-1, 4))


def make_tasks(plan: Plan, models: list[DesignModel], settings: AepSettings) -> list[Task]:
    """One engine task per run, keyed by the model, the run settings and the run's values."""
    settings_text = json.dumps({**settings.run_key(), "format": RUN_FORMAT}, sort_keys=True).encode()
    tasks = []
    for (a, *_), values in zip(plan.index, plan.values):
        model = models[a]
        key = hashlib.sha256(model.digest.encode() + settings_text + values.tobytes()).hexdigest()[:32]
        tasks.append(Task(key=key, model=model.name, payload=values))
    return tasks


def check_bins(models: list[DesignModel], occupied: np.ndarray, bins: Bins, settings: AepSettings) -> None:
    """Refuse, before any run, the Te bins a model cannot simulate: flux mostly above the hydro
    band (no data there), or a time step too coarse for the waves or the radiation kernel."""
    tp = bins.te / settings.te_over_tp
    for model in models:
        h = model.hydro
        for j in np.flatnonzero(occupied.any(axis=0)):
            wave = bin_wave(h, 1.0, tp[j], 0, settings)  # share and band do not depend on Hm0 or the seed
            sea = within_band(wave, h)
            share = incident_energy_flux(sea, water_depth=h.water_depth, rho=h.rho, g=h.g) / \
                incident_energy_flux(wave, water_depth=h.water_depth, rho=h.rho, g=h.g)
            where = f"Te bin {bins.te[j]:g} s, width {h.flap_width:g} m"
            if not share >= MIN_FLUX_IN_BAND:
                raise AepError(f"{where}: only {100 * share:.0f} % of the simulated flux lies in the hydro band "
                               f"[{h.omega[0]:g}, {h.omega[-1]:g}] rad/s: compute the hydro data to higher "
                               "frequencies")
            try:
                check_time_step(h, settings.dt, sea)
            except ValueError as e:
                raise AepError(f"{where}: {e}") from None


@dataclass
class SweepResult:
    """The sweep's Dataset (bins x designs, see :func:`assemble`), the engine's figures, the best designs."""

    dataset: xr.Dataset
    stats: EngineStats
    best: dict = field(default_factory=dict)


def run_sweep(records: SeaStateRecords, widths: Sequence[float], dampings: Sequence, engine: Engine, *,
              hydro_fn: Callable[[float], HingeHydro], settings: AepSettings = AepSettings(),
              store_dir=None, progress: Progress | None = None,
              on_chunk: Callable[[int, int], None] | None = None) -> SweepResult:
    """Power matrices and MAEP of every design (width x damping) over the occupied bins of ``records``.

    ``hydro_fn(width)`` gives each width's hydro database (called once per width,
    in this process); ``store_dir`` keeps finished chunks for resuming (None: no
    resume). ``on_chunk`` and ``progress`` as in :meth:`Engine.run`.
    """
    widths, dampings = parse_widths(widths), parse_dampings(dampings)
    bins = Bins.covering(records.hm0, records.te, hm0_width=settings.hm0_bin, te_width=settings.te_bin)
    occ = occurrence_matrix(records, bins)
    occupied = occ.record_count.values > 0
    models = [design_model(hydro_fn(w), settings.dt) for w in widths]
    for w, m in zip(widths, models):
        if abs(m.hydro.flap_width - w) > 1e-9 * w:
            raise AepError(f"hydro_fn({w:g}) returned the hydro of a {m.hydro.flap_width:g} m wide flap")
    check_bins(models, occupied, bins, settings)
    seeds = wave_seeds(occupied, bins, settings)
    plan = plan_runs(occupied, bins, seeds, len(widths), dampings, settings)
    tasks = make_tasks(plan, models, settings)
    engine.run_on_workers(warm_up)
    outcome = engine.run(tasks, {m.name: m for m in models}, simulate_chunk, args=(settings,),
                         chunk_tasks=settings.chunk_runs, progress=progress, on_chunk=on_chunk,
                         store=ChunkStore(store_dir) if store_dir is not None else None)
    runs = np.full((len(widths), len(dampings), *occupied.shape, settings.seeds, len(RUN_FIELDS)), np.nan)
    if tasks:
        runs[tuple(plan.index.T)] = np.stack([outcome.results[t.key] for t in tasks])
    ds = assemble(occ, runs, seeds, widths, dampings, models, records, settings)
    best = best_designs(ds)
    ds.attrs["best_designs"] = json.dumps(best)
    return SweepResult(dataset=ds, stats=outcome.stats, best=best)
