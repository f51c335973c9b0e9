"""Headless run: waves -> dynamics -> PTO -> power -> one results object (no ROS).

:func:`simulate` runs a whole record with :class:`oswec_ros.dynamics.FlapSimulator`
(the same stepping kernel as the ROS flap-dynamics node) and returns a
:class:`SimulationResult`: an xarray Dataset of the time series (every variable
with a ``units`` attribute) and a :class:`RunSummary`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property, partial
from pathlib import Path
from typing import Callable

import numpy as np
import xarray as xr

from .dynamics import OUTPUT_FIELDS, OUTPUT_UNITS, ExcitationSeries, RadiationKernel
from .dynamics.excitation import elevation_series
from .dynamics.plant import Plant
from .frequency import optimal_passive_damping, passive_mean_power
from .hydro.coefficients import HingeHydro
from .power import PowerSummary, capture_factor, cumulative_energy, incident_energy_flux, max_abs, running_mean, summarize
from .progress import Progress
from .pto import Limits, PtoModel
from .spec import DEFAULT_SETTINGS, whole_steps
from .waves import WaveField

_DESCRIPTIONS = {
    "pitch": "flap pitch about the hinge, positive top towards +x",
    "pitch_rate": "pitch rate", "pitch_acc": "pitch acceleration",
    "surge_top": "surge displacement of the flap top",
    "torque_excitation": "wave excitation torque", "torque_radiation": "radiation memory torque",
    "torque_added_mass": "infinite-frequency added-mass torque -A_inf theta''",
    "torque_hydrostatic": "hydrostatic + gravity restoring torque -C_h theta",
    "torque_drag": "quadratic drag torque", "torque_pto": "PTO torque on the flap",
    "torque_total": "sum of the torques (= I_h theta'')",
    "force_surge_excitation": "wave excitation surge force", "force_surge_radiation": "radiation memory surge force",
    "force_surge_added_mass": "infinite-frequency added-mass surge force",
    "force_surge_hydrostatic": "hydrostatic surge force (zero in linear theory)",
    "force_surge_drag": "drag torque over the wave-load lever arm",
    "force_surge_pto": "PTO torque over the wave-load lever arm", "force_surge_total": "sum of the surge forces",
    "power": "absorbed PTO power -torque_pto * pitch_rate",
    "power_mean": "running mean of the absorbed power since t = 0", "energy": "absorbed energy since t = 0",
    "capture_factor_step": "the study's per-step capture factor P(t) / (J W)",
    "elevation": "surface elevation at the flap, ramp included",
}


#: [rad] the pitch beyond which a run is outside linear theory's range: the small-angle model's
#: restoring torque C_h theta is already 2 % above C_h sin(theta) there, and the flap's wetted
#: geometry (the BEM's, at theta = 0) has moved by 20 degrees. Summaries count the steps beyond it.
LINEAR_PITCH = 0.35


@dataclass(frozen=True)
class RunSummary:
    """One run: the power figures (:class:`oswec_ros.power.PowerSummary`) and what produced them."""

    power: PowerSummary
    duration: float       # [s]
    dt: float             # [s]
    n_steps: int          # [-]
    wave_kind: str
    hs: float             # [m] significant height (H for regular waves)
    tp: float             # [s] peak period (T for regular waves)
    seed: int
    pto: str
    pto_gains: dict       # name -> SI value
    max_abs_pitch: float  # [rad]
    max_abs_torque_pto: float  # [N m]
    flap_width: float     # [m]
    rho: float            # [kg/m^3]
    g: float              # [m/s^2]
    #: [-] what the same flap would capture in the same sea with its optimal passive damping
    #: (frequency domain, :func:`optimal_passive_capture_factor`); NaN without a wave field
    optimal_passive_capture_factor: float = math.nan
    steps_beyond_linear: int = 0   # [-] steps with |pitch| > LINEAR_PITCH: outside linear theory's range
    steps_beyond_stroke: int = 0   # [-] steps with |pitch| > the plant's stroke limit (its end stop acting)
    stroke_limit: float | None = None  # [rad] the plant's; None: none

    def to_dict(self) -> dict:
        """Flat JSON-ready dict (power figures at the top level)."""
        d = asdict(self)
        return {**d.pop("power"), **d}


def validity_note(summary: dict) -> str:
    """What a run (:meth:`RunSummary.to_dict` form) says about its own validity; "" when it stayed
    inside linear theory's range and the stroke."""
    notes = []
    if summary.get("steps_beyond_linear"):
        notes.append(f"{summary['steps_beyond_linear']} steps beyond {math.degrees(LINEAR_PITCH):.0f} deg pitch "
                     f"(outside linear theory's range)")
    if summary.get("steps_beyond_stroke"):
        notes.append(f"{summary['steps_beyond_stroke']} steps beyond the {summary['stroke_limit']:g} rad stroke "
                     f"limit (the end stop acting)")
    return "; ".join(notes)


class SimulationResult:
    """Time series (``dataset``, dim ``time``) and ``summary`` of one run.

    ``rows`` are the run's output rows (columns ``OUTPUT_FIELDS``, first row t = 0); the
    Dataset is built from them on first use, without copying them, and so are the surge
    forces a batch run left out (``complete_rows``, e.g. :meth:`DeferredSurge.fill`): a caller
    that needs only the summary, e.g. a sweep, never pays for them.
    """

    def __init__(self, rows: np.ndarray, summary: RunSummary, build_dataset: Callable[[], xr.Dataset],
                 complete_rows: Callable[[], None] | None = None):
        self._rows, self.summary, self._build_dataset = rows, summary, build_dataset
        self._complete_rows = complete_rows

    @property
    def rows(self) -> np.ndarray:
        self._complete()
        return self._rows

    @cached_property
    def dataset(self) -> xr.Dataset:
        self._complete()  # first: the Dataset shares the rows
        return self._build_dataset()

    def _complete(self) -> None:
        if self._complete_rows is not None:
            self._complete_rows()
            self._complete_rows = None

    def to_netcdf(self, path: str | Path) -> None:
        """Write the time series (NetCDF4) with the summary in the global attributes."""
        self.dataset.to_netcdf(path)


def optimal_passive_capture_factor(hydro: HingeHydro, wave, flux: float) -> float:
    """Capture factor [-] of the flap ``hydro`` in ``wave`` with its optimal passive damping
    (:func:`oswec_ros.pto.optimal_passive_damping`): the frequency-domain mean power
    (:func:`oswec_ros.pto.passive_mean_power`) over ``flux`` [W/m] x the flap width.

    The yardstick a run's own capture factor is read against; NaN for anything but a
    :class:`WaveField` with wave energy (still water, a given excitation series), and without the
    database's coefficients (a summary rebuilt from a bag's hydro scalars, :mod:`oswec_ros.record.summary`).
    """
    if not isinstance(hydro, HingeHydro) or not isinstance(wave, WaveField) or not flux > 0 \
            or not np.any(np.asarray(wave.amplitude) > 0):
        return math.nan
    power = passive_mean_power(hydro, wave, optimal_passive_damping(hydro, wave))
    return capture_factor(power, flux, hydro.flap_width)


def _wave_info(wave):
    if isinstance(wave, WaveField):
        return wave.kind, float(wave.hs), float(wave.tp), int(wave.seed)
    if isinstance(wave, ExcitationSeries):
        return "excitation_series", math.nan, math.nan, -1
    return "still_water", 0.0, 0.0, -1


def _elevation(wave, t, dt):
    if isinstance(wave, WaveField):
        on_grid = t[0] == 0.0 and np.allclose(t, dt * np.arange(t.size), rtol=0.0, atol=1e-9 * dt)
        return elevation_series(wave, dt, t.size) if on_grid else wave.elevation(t)
    if isinstance(wave, ExcitationSeries):
        return wave.elevation[: t.size]
    return np.zeros_like(t)


def simulate(hydro: HingeHydro, wave: WaveField | ExcitationSeries | None, pto_model: PtoModel,
             duration: float = DEFAULT_SETTINGS.duration, dt: float = DEFAULT_SETTINGS.dt, *,
             limits: Limits | None = None, window_start: float | None = None, drag: float = 0.0,
             pitch0: float = 0.0, pitch_rate0: float = 0.0, kernel: RadiationKernel | None = None,
             water_depth: float | None = None,
             rho: float | None = None, g: float | None = None, radiation: str = "convolution",
             progress: Progress | None = None) -> SimulationResult:
    """Run ``duration`` [s] at step ``dt`` [s] under ``pto_model`` on the :class:`Plant` of one flap
    with the machine's ``limits`` (:class:`oswec_ros.pto.Limits`; default: none).

    ``window_start`` [s]: start of the window for the mean power (default: the
    wave's ramp time, i.e. the steady part). ``rho``/``g`` for the incident energy
    flux default to the hydro data's (the capture factor is then consistent with
    the loads). ``radiation``: 'convolution' or 'state_space'. ``progress``: see
    :mod:`oswec_ros.progress` (the time steps done).
    """
    n_steps = whole_steps(duration, dt)
    plant = Plant(hydro, wave, dt, limits=limits, pitch0=pitch0, pitch_rate0=pitch_rate0, drag=drag,
                  kernel=kernel, water_depth=water_depth, radiation=radiation)
    rows = np.empty((n_steps + 1, 1, len(OUTPUT_FIELDS)))
    rows[0] = plant.initial_rows
    _run(plant, pto_model, n_steps, progress, rows[1:])
    surge = plant.deferred_surge
    return result_from_rows(rows[:, 0], hydro, wave, dt, pto_name=pto_model_name(pto_model),
                            pto_gains={**getattr(pto_model, "gains", {}), **plant.limits[0].gains},
                            stroke_limit=plant.limits[0].stroke_limit, window_start=window_start, rho=rho, g=g, radiation=radiation,
                            complete_rows=surge and surge.fill)


def pto_model_name(model) -> str:
    """The name a run's summary gives its PTO law (a bare command: 'command')."""
    return getattr(model, "name", "command")


def result_from_rows(rows: np.ndarray, hydro: HingeHydro, wave: WaveField | ExcitationSeries | None,
                     dt: float, *, pto_name: str, pto_gains: dict, stroke_limit: float = math.inf,
                     window_start: float | None = None,
                     rho: float | None = None, g: float | None = None,
                     radiation: str = "convolution",
                     complete_rows: Callable[[], None] | None = None) -> SimulationResult:
    """The result of a run from its output rows (columns ``OUTPUT_FIELDS``, first row t = 0).

    Shared by :func:`simulate` and the ROS twin's run record, so both report the
    same figures. Defaults as in :func:`simulate`; ``window_start`` defaults to the
    ramp time, or half the run when the run is shorter than twice the ramp.
    ``stroke_limit`` [rad]: the plant's, for the count of steps beyond it. ``complete_rows``: fills
    the columns the summary does not read and the run left out (:attr:`SimulationResult.rows`).
    """
    rho = hydro.rho if rho is None else rho
    g = hydro.g if g is None else g
    t = rows[:, 0]
    duration = float(t[-1] - t[0])
    flux = incident_energy_flux(wave, water_depth=hydro.water_depth, rho=rho, g=g) if isinstance(wave, WaveField) else math.nan
    if window_start is None:
        window_start = min(wave.ramp_time, duration / 2) if isinstance(wave, WaveField) else 0.0
    power = rows[:, _col("power")]
    psum = summarize(t, power, flux=flux, width=hydro.flap_width, window_start=window_start)
    kind, hs, tp, seed = _wave_info(wave)
    pitch = np.abs(rows[1:, _col("pitch")])
    summary = RunSummary(
        power=psum, duration=duration, dt=float(dt), n_steps=rows.shape[0] - 1, wave_kind=kind, hs=hs, tp=tp,
        seed=seed, pto=pto_name, pto_gains={k: float(v) for k, v in pto_gains.items()},
        max_abs_pitch=max_abs(rows[:, _col("pitch")]),
        max_abs_torque_pto=max_abs(rows[:, _col("torque_pto")]),
        flap_width=hydro.flap_width, rho=rho, g=g,
        optimal_passive_capture_factor=optimal_passive_capture_factor(hydro, wave, flux),
        steps_beyond_linear=int(np.count_nonzero(pitch > LINEAR_PITCH)),
        steps_beyond_stroke=int(np.count_nonzero(pitch > stroke_limit)),
        stroke_limit=None if math.isinf(stroke_limit) else float(stroke_limit),
    )
    return SimulationResult(rows, summary, partial(_dataset, rows, wave, dt, summary, hydro, radiation),
                            complete_rows)


def _col(name: str) -> int:
    return OUTPUT_FIELDS.index(name)


def _run(plant: Plant, pto_model, n_steps: int, progress: Progress | None, out: np.ndarray) -> None:
    if progress is None:
        plant.run([pto_model], n_steps, out=out, surge=False)
        return
    progress(0, n_steps, "time stepping")
    plant.run([pto_model], n_steps, progress=lambda done: progress(done, n_steps, "time stepping"), out=out,
              surge=False)


def _dataset(rows, wave, dt: float, summary: RunSummary, hydro: HingeHydro, radiation: str) -> xr.Dataset:
    t = rows[:, 0]
    elevation = _elevation(wave, t, dt)
    data = {name: rows[:, i] for i, name in enumerate(OUTPUT_FIELDS) if name != "t"}
    data["power_mean"] = running_mean(t, data["power"])
    data["energy"] = cumulative_energy(t, data["power"])
    incident = summary.power.incident_power
    data["capture_factor_step"] = data["power"] / incident if incident > 0 else np.full_like(t, np.nan)
    data["elevation"] = elevation
    units = {**OUTPUT_UNITS, "power_mean": "W", "energy": "J", "capture_factor_step": "1", "elevation": "m"}
    ds = xr.Dataset(
        {name: ("time", values, {"units": units[name], "long_name": _DESCRIPTIONS[name]})
         for name, values in data.items()},
        coords={"time": ("time", t, {"units": "s", "long_name": "simulation time"}),
                "step": ("time", np.arange(t.size), {"units": "1", "long_name": "step index k"})},
    )
    # (netCDF has no None: an absent value, e.g. no stroke limit, is left out)
    attrs = {k: v for k, v in summary.to_dict().items() if k != "pto_gains" and v is not None}
    attrs.update({f"pto_gain_{k}": v for k, v in summary.pto_gains.items()})
    attrs["hydro_source"] = str(hydro.meta.get("source", ""))
    attrs["water_depth"] = hydro.water_depth
    attrs["radiation"] = radiation
    attrs["sign_convention"] = "absorbed power = -torque_pto * pitch_rate > 0; loads act on the flap"
    ds.attrs = {k: (float(v) if isinstance(v, float) else v) for k, v in attrs.items()}
    return ds
