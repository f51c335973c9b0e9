"""Headless array runs: waves -> N coupled flaps -> per-flap PTO -> per-flap and array power (no ROS).

:func:`simulate_array` runs a whole record on the N-flap :class:`oswec_ros.dynamics.plant.Plant` and returns an
:class:`ArrayResult`: each flap's :class:`oswec_ros.chain.SimulationResult` (the single
flap's figures and time series, made by :func:`oswec_ros.chain.result_from_rows` from that
flap's rows: torque and surge-force breakdown, power, capture factor), their Dataset along
a ``flap`` dimension, and the array's totals. :func:`array_ptos` makes each flap's PTO law and limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import xarray as xr

from ..chain import SimulationResult, result_from_rows
from ..dynamics import ExcitationSeries
from ..progress import Progress
from ..dynamics.plant import Plant
from ..pto import Limits, PtoModel
from ..spec import DEFAULT_SETTINGS, whole_steps
from ..waves import WaveField
from ..dynamics.radiation import ArrayKernel
from ..hydro.coefficients import ArrayHydro
from .layout import FlapArray


@dataclass(frozen=True)
class ArrayResult:
    """One array run: ``flaps`` (one SimulationResult per flap), ``dataset`` (their series along ``flap``)."""

    flaps: tuple[SimulationResult, ...]
    dataset: xr.Dataset
    positions: np.ndarray

    @property
    def mean_power(self) -> np.ndarray:
        """Mean absorbed power of each flap after the ramp [W]."""
        return np.array([r.summary.power.mean_power for r in self.flaps])

    @property
    def total_mean_power(self) -> float:
        """Mean absorbed power of the array [W]."""
        return float(np.sum(self.mean_power))

    def interaction_factor(self, isolated_mean_power) -> float:
        """q = P_array / sum of the isolated flaps' P [-] (``isolated_mean_power``: one value, or one per flap [W])."""
        iso = np.broadcast_to(np.asarray(isolated_mean_power, float), (len(self.flaps),))
        return self.total_mean_power / float(np.sum(iso))

    def summary(self) -> dict:
        """JSON-ready figures: per flap (the single flap's summary) and the array's total."""
        return {"n_flaps": len(self.flaps), "positions": np.asarray(self.positions).tolist(),
                "total_mean_power": self.total_mean_power,
                "flaps": [r.summary.to_dict() for r in self.flaps]}


def array_ptos(array: FlapArray, hydro: ArrayHydro, dt: float = 0.1, wave: WaveField | None = None
               ) -> tuple[list[PtoModel], list[Limits]]:
    """Each flap's own PTO law (its PtoConfig's controller of the registry, reset on its own
    coefficients, :meth:`ArrayHydro.flap`) and the machine's limits of each flap."""
    from ..control import controller_pto, pto_controller
    limits = [Limits.of_pto(cfg) for cfg in array.ptos]
    return ([controller_pto(*pto_controller(cfg), hydro.flap(i), dt, wave, lim)
             for i, (cfg, lim) in enumerate(zip(array.ptos, limits))], limits)


def simulate_array(hydro: ArrayHydro, wave: WaveField | Sequence[ExcitationSeries] | None,
                   pto_models: Sequence[PtoModel], duration: float = DEFAULT_SETTINGS.duration,
                   dt: float = DEFAULT_SETTINGS.dt, *,
                   limits: Limits | Sequence[Limits] | None = None, window_start: float | None = None, drag=0.0,
                   pitch0=0.0, pitch_rate0=0.0, kernel: ArrayKernel | None = None, water_depth: float | None = None,
                   progress: Progress | None = None) -> ArrayResult:
    """Run ``duration`` [s] at ``dt`` [s] with one PTO law per flap under ``limits`` (one, or one
    per flap); options as :func:`oswec_ros.chain.simulate`."""
    n_steps = whole_steps(duration, dt)
    plant = Plant(hydro, wave, dt, limits=limits, pitch0=pitch0, pitch_rate0=pitch_rate0, drag=drag, kernel=kernel,
                  water_depth=water_depth)
    if progress is not None:
        progress(0, n_steps, "time stepping")
    rows = plant.run(pto_models, n_steps, progress=None if progress is None else
                     (lambda done: progress(done, n_steps, "time stepping")))
    rows = np.concatenate([plant.initial_rows[None], rows])
    results = tuple(result_from_rows(rows[:, i], plant.flaps[i], _flap_wave(wave, i), dt,
                                     pto_name=getattr(m, "name", "command"),
                                     pto_gains={**getattr(m, "gains", {}), **plant.limits[i].gains},
                                     stroke_limit=plant.limits[i].stroke_limit, window_start=window_start)
                    for i, m in enumerate(pto_models))
    return array_result(results, hydro)


def array_result(results: Sequence[SimulationResult], hydro: ArrayHydro) -> ArrayResult:
    """The ArrayResult of every flap's SimulationResult (a headless run's or a twin run's)."""
    results = tuple(results)
    return ArrayResult(flaps=results, dataset=_dataset(results, hydro), positions=np.asarray(hydro.positions))


def _flap_wave(wave, i):
    """The sea of flap i: the shared wave field, or its own excitation series."""
    return wave if wave is None or isinstance(wave, WaveField) else wave[i]


def _dataset(results, hydro: ArrayHydro) -> xr.Dataset:
    flap_dim = xr.DataArray(np.arange(1, len(results) + 1), dims="flap", attrs={"units": "1", "long_name": "flap number"})
    ds = xr.concat([r.dataset for r in results], dim=flap_dim, combine_attrs="drop_conflicts")
    ds = ds.assign_coords(flap_x=("flap", hydro.positions[:, 0], {"units": "m"}),
                          flap_y=("flap", hydro.positions[:, 1], {"units": "m"}))
    total = sum(r.summary.power.mean_power for r in results)
    ds.attrs["array_total_mean_power"] = float(total) if math.isfinite(total) else math.nan
    return ds
