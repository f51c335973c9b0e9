"""Design sweeps: flap width x PTO damping over a port's occupied Hm0 x Te bins, on the engine.

Per width, ``hydro_fn(width)`` gives the flap's hydro database once (by default
the study's sizing rule, :func:`oswec_ros.design.flap_device` at the point's
depth, through the cached BEM :func:`oswec_ros.hydro.get_hydro`); with its
radiation kernel it travels to the workers as one :class:`DesignModel`.

A run is one time-domain simulation (:class:`oswec_ros.dynamics.plant.Plant`
with the registry's damper, :class:`oswec_ros.control.passive.Damper`) of a seeded irregular
sea (:func:`oswec_ros.waves.irregular_wave`) at the bin centre: Hm0, and
Tp = Te / alpha for the spectral shape. Its capture width is the mean absorbed
power after the ramp over the incident flux of the simulated sea (the shared
figures of :mod:`oswec_ros.power`). Components above the hydro band carry no
excitation (none is known there); their share of the flux is reported per bin
(``flux_in_band``) and counted in J, so the capture width is conservative.
Damping "optimal" is each bin's optimal constant damping
(:func:`oswec_ros.frequency.optimal_passive_damping`, spectral). Every design sees the
same wave seeds in a bin (common random numbers: design differences are not
seed noise). The frequency-domain power of the same components and damping is
the cross-check (:func:`oswec_ros.frequency.passive_mean_power`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import xarray as xr

from ..control import ControllerPto, plant_description
from ..control.passive import Damper
from ..dynamics import OUTPUT_FIELDS, DivergenceError, RadiationKernel, check_time_step, radiation_kernel
from ..dynamics.plant import Plant
from ..frequency import optimal_passive_damping, passive_mean_power
from ..hydro.coefficients import HingeHydro
from ..power import incident_energy_flux, max_abs, summarize
from ..progress import Progress
from ..waves import WaveField, energy_period_factor, irregular_wave
from .engine import ChunkStore, Engine, EngineStats, Task
from .matrices import (BIN_DIMS, HOURS_PER_YEAR, SECONDS_PER_HOUR, AepError, Bins, SeaStateRecords, annual_energy, annual_energy_uncertainty,
                       mean_power_matrix, occurrence_matrix, seed_statistics)

OPTIMAL = "optimal"
#: values returned per run, in this order
RUN_FIELDS = ("mean_power", "energy_flux", "capture_width", "flux_in_band", "max_abs_torque_pto",
              "max_abs_pitch", "pto_damping", "fd_mean_power", "diverged")
RUN_UNITS = ("W", "W/m", "m", "1", "N m", "rad", "N m s/rad", "W", "1")
MIN_FLUX_IN_BAND = 0.5   # a bin whose simulated flux lies mostly outside the hydro band is refused
RUN_FORMAT = 1           # bump when a change alters the numbers of a stored run
DESIGN_DIMS = ("width", "damping")


# ---------------------------------------------------------------- settings
@dataclass(frozen=True)
class AepSettings:
    """Settings of the runs and bins (SI units)."""

    seeds: int = 3                 # runs per bin and design
    duration: float = 600.0        # simulated time per run [s]
    dt: float = 0.1                # time step [s]
    ramp_time: float = 100.0       # wave ramp [s]; the power window starts there
    spectrum: str = "pm"           # 'pm' or 'jonswap'
    gamma: float = 3.3             # JONSWAP peak enhancement [-]
    n_components: int = 500        # wave components per run
    base_seed: int = 0             # root of the per-bin wave seeds
    hm0_bin: float = 0.5           # [m]
    te_bin: float = 1.0            # [s]
    chunk_runs: int | None = None  # runs per Dask task (None: engine.chunk_size)

    def __post_init__(self):
        if self.seeds < 1:
            raise AepError(f"seeds must be >= 1, got {self.seeds}")
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise AepError(f"dt must be > 0 [s], got {self.dt!r}")
        n = round(self.duration / self.dt)
        if abs(n * self.dt - self.duration) > 1e-6 * self.dt:
            raise AepError(f"duration ({self.duration} s) must be a multiple of dt ({self.dt} s)")
        if not (0 <= self.ramp_time < self.duration - 10 * self.dt):
            raise AepError(f"the run ({self.duration} s) must outlast the ramp ({self.ramp_time} s) by at "
                           f"least 10 steps: the mean power is taken after the ramp")
        if self.spectrum not in ("pm", "jonswap"):
            raise AepError(f"spectrum must be 'pm' or 'jonswap', got {self.spectrum!r}")
        if self.n_components < 1 or self.base_seed < 0:
            raise AepError("n_components must be >= 1 and base_seed >= 0")
        if self.chunk_runs is not None and self.chunk_runs < 1:
            raise AepError(f"chunk_runs must be >= 1, got {self.chunk_runs}")

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def te_over_tp(self) -> float:
        return energy_period_factor(self.spectrum, self.gamma)

    def run_key(self) -> dict:
        """The settings that change a run's numbers (for the chunk keys)."""
        return {k: getattr(self, k) for k in ("duration", "dt", "ramp_time", "spectrum", "gamma", "n_components")}


def parse_dampings(values: str | Sequence) -> list:
    """PTO dampings: numbers [N m s/rad] > 0 or 'opt'/'optimal' (each bin's optimum), e.g. "opt,1e7"."""
    items = [v.strip() for v in values.split(",") if v.strip()] if isinstance(values, str) else list(values)
    out = []
    for v in items:
        if isinstance(v, str) and v.lower() in ("opt", OPTIMAL):
            out.append(OPTIMAL)
            continue
        try:
            c = float(v)
        except (TypeError, ValueError):
            raise AepError(f"damping {v!r} is neither a number [N m s/rad] nor 'opt'") from None
        if not (c > 0 and math.isfinite(c)):
            raise AepError(f"damping must be > 0 [N m s/rad], got {v!r}")
        out.append(c)
    if not out or len(set(out)) != len(out):
        raise AepError(f"dampings must be a non-empty list without repeats, got {items}")
    return out


def parse_widths(values: str | Sequence) -> list[float]:
    """Flap widths [m] > 0, e.g. "14,18,22"."""
    items = [v for v in values.split(",") if v.strip()] if isinstance(values, str) else list(values)
    try:
        widths = [float(v) for v in items]
    except ValueError:
        raise AepError(f"widths must be numbers [m], got {values!r}") from None
    if not widths or any(not (w > 0) for w in widths) or len(set(widths)) != len(widths):
        raise AepError(f"widths must be positive, without repeats, got {values!r}")
    return sorted(widths)


def damping_label(value) -> str:
    return OPTIMAL if value == OPTIMAL else f"{value:.4g}"


# ----------------------------------------------------------------- models
@dataclass(frozen=True)
class DesignModel:
    """What a worker needs for one flap width: the hydro database and its kernel at dt."""

    name: str
    hydro: HingeHydro
    kernel: RadiationKernel
    digest: str


def hydro_digest(hydro: HingeHydro) -> str:
    """sha256 of every coefficient of ``hydro`` (meta and IRFs aside): the model's identity."""
    sha = hashlib.sha256()
    for f in dataclasses.fields(hydro):
        if f.name not in ("meta", "irf"):
            sha.update(f.name.encode())
            sha.update(np.ascontiguousarray(getattr(hydro, f.name)).tobytes())
    return sha.hexdigest()


def design_model(hydro: HingeHydro, dt: float) -> DesignModel:
    digest = hydro_digest(hydro)
    return DesignModel(name=f"w{hydro.flap_width:g}-{digest[:12]}", hydro=hydro,
                       kernel=radiation_kernel(hydro, dt), digest=digest)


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


# -------------------------------------------------------------------- runs
def within_band(wave: WaveField, hydro: HingeHydro) -> WaveField:
    """The components of ``wave`` inside the hydro band (the others have no excitation data)."""
    keep = (wave.omega >= hydro.omega[0]) & (wave.omega <= hydro.omega[-1])
    return dataclasses.replace(wave, omega=wave.omega[keep], amplitude=wave.amplitude[keep],
                               phase=wave.phase[keep])


def bin_wave(hydro: HingeHydro, hm0: float, tp: float, seed: int, settings: AepSettings) -> WaveField:
    """The seeded sea of a run, in the hydro's depth."""
    return irregular_wave(hm0, tp, spectrum=settings.spectrum, gamma=settings.gamma, seed=int(seed),
                          n_components=settings.n_components, ramp_time=settings.ramp_time,
                          water_depth=hydro.water_depth)


@dataclass(frozen=True)
class SeaFigures:
    """What a run's figures need from its sea state and damping, the same for every wave seed
    (the phases do not enter): flux J [W/m], in-band share [-], damping [N m s/rad], FD power [W]."""

    flux: float
    in_band: float
    damping: float
    fd_power: float


def sea_figures(model: DesignModel, hm0: float, tp: float, damping: float, settings: AepSettings) -> SeaFigures:
    """:class:`SeaFigures` of a sea state (seed-independent); ``damping`` NaN means the bin's optimum."""
    h = model.hydro
    wave = bin_wave(h, hm0, tp, 0, settings)
    flux = incident_energy_flux(wave, water_depth=h.water_depth, rho=h.rho, g=h.g)
    sea = within_band(wave, h)
    c = optimal_passive_damping(h, sea) if math.isnan(damping) else float(damping)
    in_band = incident_energy_flux(sea, water_depth=h.water_depth, rho=h.rho, g=h.g) / flux
    return SeaFigures(flux, in_band, c, passive_mean_power(h, sea, c))


def simulate_run(model: DesignModel, hm0: float, tp: float, seed: int, damping: float,
                 settings: AepSettings, figures: SeaFigures | None = None, rows: np.ndarray | None = None) -> np.ndarray:
    """One run -> the :data:`RUN_FIELDS` values; ``damping`` NaN means the bin's optimum.

    ``figures`` (:func:`sea_figures`, computed here when None) and ``rows`` (room for the
    n_steps + 1 output rows) let a chunk share them between runs. A run whose flap blows
    up (|pitch| past pi/2: the design is outside linear theory in that sea) is a result,
    not a crash: its time-domain values are NaN and ``diverged`` is 1.
    """
    h = model.hydro
    fig = sea_figures(model, hm0, tp, damping, settings) if figures is None else figures
    sea = within_band(bin_wave(h, hm0, tp, seed, settings), h)
    rows = np.empty((settings.n_steps + 1, 1, len(OUTPUT_FIELDS))) if rows is None else rows
    plant = Plant(h, sea, settings.dt, kernel=model.kernel)
    rows[0] = plant.initial_rows
    damper = ControllerPto(Damper(fig.damping), plant_description(h, settings.dt, sea_state=sea))
    try:
        plant.run([damper], settings.n_steps, out=rows[1:], surge=False)  # power only
    except DivergenceError:
        return np.array([math.nan, fig.flux, math.nan, fig.in_band, math.nan, math.nan, fig.damping,
                         fig.fd_power, 1.0])
    rows = rows[:, 0]
    power = summarize(rows[:, 0], rows[:, _POWER], flux=fig.flux, width=h.flap_width, window_start=settings.ramp_time)
    return np.array([power.mean_power, fig.flux, power.capture_width, fig.in_band,
                     max_abs(rows[:, _TORQUE_PTO]), max_abs(rows[:, _PITCH]), fig.damping,
                     fig.fd_power, 0.0])


_POWER, _TORQUE_PTO, _PITCH = (OUTPUT_FIELDS.index(n) for n in ("power", "torque_pto", "pitch"))


def simulate_chunk(model: DesignModel, runs: np.ndarray, settings: AepSettings) -> np.ndarray:
    """The runs of a task: rows (hm0, tp, seed, damping) -> (n, len(RUN_FIELDS)).

    The seed-independent figures are computed once per (hm0, tp, damping) in the process
    (:func:`process_sea_figures`), and one block of output rows serves every run: no time
    series outlives its run.
    """
    rows = np.empty((settings.n_steps + 1, 1, len(OUTPUT_FIELDS)))
    out = np.empty((len(runs), len(RUN_FIELDS)))
    for i, (hm0, tp, seed, damping) in enumerate(runs):
        out[i] = simulate_run(model, hm0, tp, seed, damping, settings,
                              process_sea_figures(model, hm0, tp, damping, settings), rows)
    return out


_SEA_FIGURES: dict[tuple, SeaFigures] = {}
_SEA_FIGURES_MAX = 4096  # entries kept per process (a few hundred bytes each)


def process_sea_figures(model: DesignModel, hm0: float, tp: float, damping: float,
                        settings: AepSettings) -> SeaFigures:
    """:func:`sea_figures`, computed once per process (a worker: once per sweep, whatever its chunks;
    the optimal damping alone costs about a run). Keyed by the model's hydro digest."""
    key = (model.digest, np.array([hm0, tp, damping]).tobytes(), settings)  # bytes: a NaN damping matches itself
    figures = _SEA_FIGURES.get(key)
    if figures is None:
        if len(_SEA_FIGURES) >= _SEA_FIGURES_MAX:
            _SEA_FIGURES.clear()
        figures = _SEA_FIGURES[key] = sea_figures(model, hm0, tp, damping, settings)
    return figures


def forget_sea_figures() -> None:
    """Empty this process's :func:`process_sea_figures` (a benchmark's repeat starts as a fresh sweep)."""
    _SEA_FIGURES.clear()


def warm_up() -> None:
    """One tiny run in this process, so that compiled code and lazy imports are loaded before timing."""
    from ..hydro.analytic import analytic_hydro

    settings = AepSettings(seeds=1, duration=3.0, ramp_time=1.0, n_components=10)
    simulate_run(design_model(analytic_hydro(omega=np.linspace(0.1, 4.0, 40)), settings.dt), 1.0, 8.0, 0,
                 math.nan, settings)


# ------------------------------------------------------------------ planning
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


# ------------------------------------------------------------------ sweep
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


def assemble(occ: xr.Dataset, runs: np.ndarray, seeds: np.ndarray, widths: list[float], dampings: list,
             models: list[DesignModel], records: SeaStateRecords, settings: AepSettings) -> xr.Dataset:
    """One Dataset over (width, damping, hm0, te[, seed]) from the run values (NaN where not run)."""
    dims = (*DESIGN_DIMS, *BIN_DIMS, "seed")
    labels = [damping_label(d) for d in dampings]
    coords = {"width": ("width", widths, {"units": "m", "long_name": "flap width"}),
              "damping": ("damping", labels, {"units": "1",
                                              "long_name": "PTO damping setting ('optimal': each bin's)"}),
              "damping_value": ("damping", [math.nan if d == OPTIMAL else d for d in dampings],
                                {"units": "N m s/rad"}),
              "seed": ("seed", np.arange(settings.seeds), {"units": "1", "long_name": "run index in the bin"}),
              "tp": ("te", occ.te.values / settings.te_over_tp, {"units": "s", "long_name": "simulated Tp"})}
    ds = occ.assign_coords(coords)
    run = {name: xr.DataArray(runs[..., f], dims=dims, attrs={"units": unit})
           for f, (name, unit) in enumerate(zip(RUN_FIELDS, RUN_UNITS))}
    ds["wave_seed"] = (("hm0", "te", "seed"), seeds, {"units": "1",
                                                      "long_name": "wave phase seed (-1: empty bin, not run)"})
    for name in ("mean_power", "energy_flux", "capture_width", "max_abs_torque_pto", "max_abs_pitch"):
        ds[f"run_{name}"] = run[name].assign_attrs(long_name=f"{name} of each run, simulated sea state")
    ds = ds.merge(_bin_matrices(ds, run))
    ds = ds.merge(_design_figures(ds))
    ds["natural_period"] = ("width", [m.hydro.natural_period for m in models], {"units": "s"})
    ds["hydro_digest"] = ("width", [m.digest for m in models], {"units": "1", "long_name": "sha256 of the hydro"})
    ds.attrs = _provenance(records, settings, ds)
    return ds


def _bin_matrices(ds: xr.Dataset, run: dict) -> xr.Dataset:
    diverged = run["diverged"].sum("seed").astype(np.int64)
    # a bin where some runs blew up has no capture width: the survivors are the calmer seas
    stats = {k: v if k == "count" else v.where(diverged == 0) for k, v in seed_statistics(run["capture_width"]).items()}
    out = xr.Dataset({f"capture_width_{k}": v.assign_attrs(units="1" if k == "count" else "m")
                      for k, v in stats.items()})
    out["capture_width_count"] = out.capture_width_count.astype(np.int64)
    out["diverged_runs"] = diverged.assign_attrs(units="1", long_name="runs whose flap blew up (|pitch| > pi/2)")
    out["mean_power"] = mean_power_matrix(out.capture_width_mean, ds.energy_flux)
    first = {k: run[k].isel(seed=0, drop=True) for k in ("fd_mean_power", "energy_flux", "pto_damping",
                                                          "flux_in_band")}
    out["fd_capture_width"] = (first["fd_mean_power"] / first["energy_flux"]).assign_attrs(
        units="m", long_name="frequency-domain capture width of the same components and damping")
    out["fd_mean_power"] = mean_power_matrix(out.fd_capture_width, ds.energy_flux)
    out["td_fd_difference"] = (out.capture_width_mean / out.fd_capture_width - 1.0).assign_attrs(
        units="1", long_name="time-domain / frequency-domain capture width - 1")
    out["pto_damping"] = first["pto_damping"].assign_attrs(units="N m s/rad", long_name="PTO damping used")
    out["flux_in_band"] = first["flux_in_band"].assign_attrs(
        units="1", long_name="share of the simulated flux inside the hydro band (the rest: no excitation)")
    out["peak_pto_torque"] = run["max_abs_torque_pto"].max("seed").where(diverged == 0).assign_attrs(units="N m")
    return out


def _design_figures(ds: xr.Dataset) -> xr.Dataset:
    """Per design; NaN (except the FD MAEP) for a design that blew up in some occupied bin."""
    occ = ds.occurrence
    diverged = ((ds.diverged_runs > 0) & (occ > 0)).sum(BIN_DIMS)
    ok = diverged == 0
    maep = annual_energy(occ, ds.mean_power)
    maep_fd = annual_energy(occ, ds.fd_mean_power)
    mean_flux = float((occ * ds.energy_flux).where(occ > 0, 0.0).sum())
    annual_power = maep / (HOURS_PER_YEAR * SECONDS_PER_HOUR)
    return xr.Dataset({
        "maep": maep,
        "maep_uncertainty": annual_energy_uncertainty(occ, ds.energy_flux, ds.capture_width_std,
                                                      ds.capture_width_count),
        "maep_fd": maep_fd.assign_attrs(long_name="MAEP of the frequency-domain estimate"),
        "maep_td_fd_difference": (maep / maep_fd - 1.0).assign_attrs(units="1"),
        "mean_annual_power": annual_power.assign_attrs(units="W", long_name="sum occurrence x mean power"),
        "capture_width_ratio": (annual_power / (mean_flux * ds.width)).assign_attrs(
            units="1", long_name="mean annual power / (mean J x width)"),
        "design_peak_pto_torque": ds.peak_pto_torque.max(BIN_DIMS).where(ok).assign_attrs(
            units="N m", long_name="largest |PTO torque| of all runs"),
        "design_max_abs_pitch": ds.run_max_abs_pitch.max((*BIN_DIMS, "seed")).where(ok).assign_attrs(units="rad"),
        "diverged_bins": diverged.astype(np.int64).assign_attrs(
            units="1", long_name="occupied bins where some run blew up: no time-domain MAEP"),
    })


def _provenance(records: SeaStateRecords, settings: AepSettings, ds: xr.Dataset) -> dict:
    return {
        "title": f"IEC TS 62600-100 power matrices and MAEP, {records.site}"
                 + (" (SYNTHETIC hindcast)" if records.synthetic else ""),
        "site": records.site, "point_id": records.point_id, "water_depth": records.depth,
        "hindcast": records.source, "synthetic": int(records.synthetic), "records": int(records.hm0.size),
        "records_dropped_by_qc": records.n_dropped, "rho": records.rho, "g": records.g,
        "spectrum": settings.spectrum, "te_over_tp": settings.te_over_tp,
        "hours_per_year": HOURS_PER_YEAR, "settings": json.dumps(dataclasses.asdict(settings)),
        "occupied_bins": int((ds.record_count > 0).sum()), "empty_bins_skipped": int((ds.record_count == 0).sum()),
        "conventions": "bins [lower, upper); empty bins NaN and skipped; MAEP = 8766 h x sum occurrence x "
                       "capture width x J over the occupied bins; absorbed power > 0",
    }


# ------------------------------------------------------------------ best designs
def best_designs(ds: xr.Dataset) -> dict:
    """Best design by MAEP and by capture width ratio (None if no design has one), beside the study's widths."""
    from ..design import STUDY_DESIGNS

    out = {}
    for name in ("maep", "capture_width_ratio"):
        flat = ds[name].stack(design=DESIGN_DIMS)
        if flat.isnull().all():  # every design blew up somewhere
            out[name] = None
            continue
        pick = flat.isel(design=int(np.nanargmax(flat.values)))
        width = float(pick.width)
        out[name] = {"width": width, "damping": str(pick.damping.values), "value": float(pick),
                     "at_sweep_edge": len(ds.width) > 1 and width in (float(ds.width[0]), float(ds.width[-1]))}
    study = [w for w, _ in STUDY_DESIGNS.values()]
    out["study_width"] = STUDY_DESIGNS.get(ds.attrs.get("site"), (math.nan,))[0]
    out["study_range"] = [min(study), max(study)]
    return out
