"""The runs of a design sweep, as its workers compute them: one flap width's model, one sea, one damping.

A run is one time-domain simulation (:class:`oswec_ros.dynamics.plant.Plant`
with the registry's damper, :class:`oswec_ros.control.passive.Damper`) of a seeded irregular
sea (a :class:`oswec_ros.config.WaveSpec`, :func:`oswec_ros.waves.wave_field`) at the bin centre: Hm0, and
Tp = Te / alpha for the spectral shape. Its capture width is the mean absorbed
power after the ramp over the incident flux of the simulated sea (the shared
figures of :mod:`oswec_ros.power`). Components above the hydro band carry no
excitation (none is known there); their share of the flux is reported per bin
(``flux_in_band``) and counted in J, so the capture width is conservative.
Damping "optimal" is each bin's optimal constant damping
(:func:`oswec_ros.frequency.optimal_passive_damping`, spectral). The frequency-domain power of
the same components and damping is the cross-check (:func:`oswec_ros.frequency.passive_mean_power`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass

import numpy as np

from ..config import WaveSpec
from ..control import ControllerPto, plant_description
from ..control.passive import Damper
from ..dynamics import OUTPUT_FIELDS, DivergenceError, RadiationKernel, radiation_kernel
from ..dynamics.plant import Plant
from ..frequency import optimal_passive_damping, passive_mean_power
from ..hydro.coefficients import HingeHydro
from ..power import incident_energy_flux, max_abs, summarize
from ..waves import WaveField, wave_field
from .settings import AepSettings

#: values returned per run, in this order
RUN_FIELDS = ("mean_power", "energy_flux", "capture_width", "flux_in_band", "max_abs_torque_pto",
              "max_abs_pitch", "pto_damping", "fd_mean_power", "diverged")
RUN_UNITS = ("W", "W/m", "m", "1", "N m", "rad", "N m s/rad", "W", "1")
RUN_FORMAT = 1           # bump when a change alters the numbers of a stored run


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


def within_band(wave: WaveField, hydro: HingeHydro) -> WaveField:
    """The components of ``wave`` inside the hydro band (the others have no excitation data)."""
    keep = (wave.omega >= hydro.omega[0]) & (wave.omega <= hydro.omega[-1])
    return dataclasses.replace(wave, omega=wave.omega[keep], amplitude=wave.amplitude[keep],
                               phase=wave.phase[keep])


def bin_wave(hydro: HingeHydro, hm0: float, tp: float, seed: int, settings: AepSettings) -> WaveField:
    """The seeded sea of a run, in the hydro's depth."""
    spec = WaveSpec(hs=hm0, tp=tp, spectrum=settings.spectrum, gamma=settings.gamma, seed=int(seed),
                    n_components=settings.n_components, ramp_time=settings.ramp_time)
    return wave_field(spec, water_depth=hydro.water_depth)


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
