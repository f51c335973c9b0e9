"""The scorecard: a controller in a fixed set of sea states against the theoretical limits (no ROS).

:func:`score_controller` runs the controller (headless with :func:`oswec_ros.chain.simulate`, or
through the lockstep twin with the runner of :mod:`oswec_ros.commands.score`) in every
sea of a seas file (config/score/seas.yaml) under the limits of a limits file
(config/score/limits.yaml) and returns one :class:`SeaScore` per sea, with the WEC control
competition's evaluation criterion (:mod:`oswec_ros.control.wecccomp`); :func:`write_report`
writes score.json, score.md and PNG plots; :func:`rank` orders several reports by the
competition's final score.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from ..chain import LINEAR_PITCH, simulate
from ..config import WaveSpec
from ..waves import wave_field
from .adapter import ControllerPto, plant_description
from ..pto import Limits
from .limits import constrained_bound, unconstrained_limit
from .registry import ControllerError, load_controller
from .wecccomp import DEFAULT_EFFICIENCY, criterion, final_score


@dataclass(frozen=True)
class SeaScore:
    """One sea state's figures. Powers [W], torque [N m], pitch [rad], times [s]."""

    sea: str
    mean_power: float
    unconstrained_limit: float
    constrained_bound: float
    ratio_unconstrained: float
    ratio_constrained: float
    peak_to_mean: float
    torque_p95: float
    pitch_p95: float
    torque_violations: int     # steps with |torque| above the limit (the PTO saturates: expect 0)
    stroke_violations: int     # steps with |pitch| above the stroke limit
    passivity_violations: int  # steps with absorbed power < 0 (reactive power)
    beyond_linear: int         # steps with |pitch| > chain.LINEAR_PITCH: outside linear theory's range
    step_time_mean: float
    step_time_max: float
    electrical_power: float = math.nan  # WECCCOMP's P_n: mean power through the PTO's efficiency [W]
    ec: float = math.nan                # WECCCOMP's evaluation criterion EC_n [W] (NaN without both limits)


def read_seas(path: str | Path) -> tuple[list[WaveSpec], list[str], float]:
    """(wave specs, names, scored duration [s]) of a seas file; ValueError naming the file and sea."""
    data = _yaml(path)
    ramp = float(data.get("ramp_time", 100.0))
    specs, names = [], []
    for i, entry in enumerate(data.get("seas") or []):
        entry = dict(entry)
        name = entry.pop("name", f"sea_{i}")
        try:
            specs.append(WaveSpec(ramp_time=ramp, **entry))
        except Exception as e:  # noqa: BLE001 - pydantic's message, on one line
            raise ValueError(f"{path}: sea {name!r}: {' '.join(str(e).split())}") from None
        names.append(name)
    if not specs:
        raise ValueError(f"{path}: no seas (expected a 'seas' list)")
    return specs, names, float(data.get("duration", 600.0))


def read_limits(path: str | Path) -> tuple[Limits, str | None]:
    """(Limits, device file or None) of a limits file."""
    data = _yaml(path)
    try:
        limits = Limits(torque_limit=float(data.get("torque_limit", math.inf)),
                        stroke_limit=float(data.get("stroke_limit", math.inf)))
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return limits, data.get("device")


def _yaml(path):
    try:
        data = yaml.safe_load(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: file not found") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping")
    return data


@dataclass(frozen=True)
class ScoredRun:
    """One sea's run as the scorecard needs it: ``dataset`` (the time series of
    :class:`oswec_ros.chain.SimulationResult`: time [s], power [W], torque_pto [N m], pitch [rad],
    power_mean [W]), ``mean_power`` [W] (after the ramp), the controller's compute time per step
    ``step_time_mean`` / ``step_time_max`` [s]; ``bag``: where the run was recorded, if it was;
    ``note``: what went wrong outside the plant (e.g. messages lost in the recording), or ""."""

    dataset: object
    mean_power: float
    step_time_mean: float
    step_time_max: float
    bag: str = ""
    note: str = ""


def headless_runner(hydro, sea: WaveSpec, wave, name: str, spec: str, params: dict, limits: Limits,
                    total: float, dt: float) -> ScoredRun:
    """The controller ``spec`` in ``wave`` (built from ``sea``) for ``total`` [s] with
    :func:`oswec_ros.chain.simulate`."""
    plant = plant_description(hydro, dt, limits=limits, sea_state=wave)
    pto = ControllerPto(load_controller(spec, params), plant)
    result = simulate(hydro, wave, pto, total, dt, limits=limits, water_depth=wave.water_depth)
    times = np.asarray(pto.step_times or [0.0])  # (a fixed command is not computed per step)
    return ScoredRun(result.dataset, result.summary.power.mean_power, float(times.mean()), float(times.max()))


def score_sea(hydro, wave, name: str, run: ScoredRun, limits: Limits, duration: float,
              efficiency: float = DEFAULT_EFFICIENCY) -> SeaScore:
    """The figures of one sea's ``run`` (ramp, then ``duration`` [s] scored) against the limits;
    the competition's criterion with a PTO of ``efficiency`` [-]."""
    ds = run.dataset.sel(time=slice(wave.ramp_time, None))
    power, torque, pitch = (np.asarray(ds[k]) for k in ("power", "torque_pto", "pitch"))
    mean = run.mean_power
    window = (wave.ramp_time, wave.ramp_time + min(duration, 200.0))
    p_lim = unconstrained_limit(hydro, wave)
    p_con = constrained_bound(hydro, wave, torque_limit=limits.torque_limit, stroke_limit=limits.stroke_limit,
                              window=window)
    return SeaScore(
        sea=name, mean_power=mean, unconstrained_limit=p_lim, constrained_bound=p_con,
        ratio_unconstrained=mean / p_lim, ratio_constrained=mean / p_con,
        peak_to_mean=float(np.max(power) / mean) if mean > 0 else math.nan,
        torque_p95=float(np.percentile(np.abs(torque), 95)), pitch_p95=float(np.percentile(np.abs(pitch), 95)),
        torque_violations=int(np.sum(np.abs(torque) > limits.torque_limit * (1 + 1e-9))),
        stroke_violations=int(np.sum(np.abs(pitch) > limits.stroke_limit)),
        passivity_violations=int(np.sum(power < 0)), beyond_linear=int(np.sum(np.abs(pitch) > LINEAR_PITCH)),
        step_time_mean=run.step_time_mean, step_time_max=run.step_time_max,
        **_criterion(power, pitch, torque, limits, efficiency))


def _criterion(power, pitch, torque, limits: Limits, efficiency: float) -> dict:
    """WECCCOMP's figures, when both limits are finite (its normalisation needs them)."""
    if not (math.isfinite(limits.torque_limit) and math.isfinite(limits.stroke_limit)):
        return {}
    c = criterion(power, pitch, torque, stroke_limit=limits.stroke_limit, torque_limit=limits.torque_limit,
                  efficiency=efficiency)
    return {"electrical_power": c.electrical_power, "ec": c.value}


def score_controller(hydro, spec: str, params: dict, seas_file, limits: Limits, dt: float = 0.1,
                     runner=headless_runner, on_sea=None, efficiency: float = DEFAULT_EFFICIENCY):
    """[(SeaScore, ScoredRun)] of ``spec`` in every sea of ``seas_file``, each run by
    ``runner(hydro, sea, wave, name, spec, params, limits, total [s], dt [s]) -> ScoredRun``
    (:func:`headless_runner`, or the lockstep twin's in :mod:`oswec_ros.commands.score`);
    ``on_sea(i, n, score, run)`` after each (progress)."""
    load_controller(spec, params)  # fail before any run
    specs, names, duration = read_seas(seas_file)
    out = []
    for i, (s, name) in enumerate(zip(specs, names)):
        wave = wave_field(s, water_depth=hydro.water_depth)
        total = round((wave.ramp_time + duration) / dt) * dt
        run = runner(hydro, s, wave, name, spec, params, limits, total, dt)
        out.append((score_sea(hydro, wave, name, run, limits, duration, efficiency), run))
        if on_sea is not None:
            on_sea(i + 1, len(specs), *out[-1])
    return out


def write_report(out: Path, spec: str, params: dict, limits: Limits, runs, device: str,
                 runner: str = "headless (chain.simulate)", efficiency: float = DEFAULT_EFFICIENCY) -> dict:
    """score.json, score.md and PNG plots in ``out``; returns the JSON document."""
    out.mkdir(parents=True, exist_ok=True)
    scores = [s for s, _ in runs]
    doc = {"controller": spec, "params": params, "device": device, "limits": asdict(limits),
           "runner": runner, "bags": {s.sea: r.bag for s, r in runs if r.bag},
           "notes": {s.sea: r.note for s, r in runs if r.note},
           "mean_ratio_unconstrained": float(np.mean([s.ratio_unconstrained for s in scores])),
           "mean_ratio_constrained": float(np.mean([s.ratio_constrained for s in scores])),
           "efficiency": efficiency, "wecccomp_score": _final(scores),
           "seas": [asdict(s) for s in scores]}
    (out / "score.json").write_text(json.dumps(doc, indent=2, default=_json) + "\n")
    (out / "score.md").write_text(markdown(doc))
    _plots(out, scores, runs)
    return doc


def _final(scores) -> float | None:
    """The competition's final score: the mean EC over the seas [W]; None without the limits."""
    ecs = [s.ec for s in scores]
    return None if any(math.isnan(e) for e in ecs) else final_score(ecs)


def _json(v):
    return None if isinstance(v, float) and not math.isfinite(v) else str(v)


def markdown(doc: dict) -> str:
    """The report's markdown table."""
    lines = [f"# Scorecard: {doc['controller']}", "",
             f"Device {doc['device']}; limits {doc['limits']}; {doc['runner']}.", "",
             "| sea | mean power [kW] | / unconstrained | / constrained | EC [kW] | peak/mean | p95 torque [kN m] | "
             "p95 pitch [deg] | stroke viol. | passivity viol. | ms/step |", "|" + "---|" * 11]
    for s in doc["seas"]:
        lines.append(f"| {s['sea']} | {s['mean_power'] / 1e3:.4g} | {s['ratio_unconstrained']:.3f} | "
                     f"{s['ratio_constrained']:.3f} | {_kw(s.get('ec'))} | {s['peak_to_mean']:.3g} | "
                     f"{s['torque_p95'] / 1e3:.4g} | "
                     f"{math.degrees(s['pitch_p95']):.3g} | {s['stroke_violations']} | "
                     f"{s['passivity_violations']} | {1e3 * s['step_time_mean']:.3g} |")
    lines += ["", f"Mean ratio to the unconstrained limit: {doc['mean_ratio_unconstrained']:.3f}; "
                  f"to the constrained bound: {doc['mean_ratio_constrained']:.3f}.", "",
              f"WECCCOMP score (mean EC over the seas, PTO efficiency {doc.get('efficiency', DEFAULT_EFFICIENCY):g}): "
              f"{_kw(doc.get('wecccomp_score'))} kW.", ""]
    lines += [f"Note, {s['sea']}: {s['beyond_linear']} steps beyond {math.degrees(LINEAR_PITCH):.0f} deg pitch, "
              f"outside linear theory's range: its figures there are the linear model's, not the flap's."
              for s in doc["seas"] if s.get("beyond_linear")]
    lines += [f"Note, {sea}: {note}" for sea, note in (doc.get("notes") or {}).items()]
    return "\n".join(lines)


def _kw(value) -> str:
    """A power [W] in kW for the tables; "n/a" for none (no limits, or a report of an older version)."""
    return "n/a" if value is None or not math.isfinite(value) else f"{value / 1e3:.4g}"


def _plots(out: Path, scores, runs) -> None:
    import matplotlib.pyplot as plt
    names = [s.sea for s in scores]
    fig, ax = plt.subplots(figsize=(8, 4))
    x = np.arange(len(names))
    ax.bar(x - 0.2, [s.ratio_unconstrained for s in scores], 0.4, label="/ unconstrained limit")
    ax.bar(x + 0.2, [s.ratio_constrained for s in scores], 0.4, label="/ constrained bound")
    ax.set_xticks(x, names, rotation=45, ha="right")
    ax.set_ylabel("mean absorbed power ratio [-]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "ratios.png", dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 4))
    for (s, r) in runs:
        ax.plot(r.dataset.time, r.dataset.power_mean / 1e3, label=s.sea)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("running mean power [kW]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "power.png", dpi=100)
    plt.close(fig)


def rank(dirs: list[Path]) -> list[tuple[str, float, float, float, str]]:
    """(controller, WECCCOMP score [W], mean ratio to the unconstrained limit, to the constrained
    bound, dir), best first by the competition's score (a report without one, last)."""
    rows = []
    for d in dirs:
        path = Path(d) / "score.json"
        if not path.is_file():
            raise ControllerError(f"--compare {d}: no score.json there")
        doc = json.loads(path.read_text())
        score = doc.get("wecccomp_score")
        rows.append((doc["controller"], math.nan if score is None else float(score),
                     doc["mean_ratio_unconstrained"], doc["mean_ratio_constrained"], str(d)))
    return sorted(rows, key=lambda r: (math.isnan(r[1]), -r[1] if not math.isnan(r[1]) else -r[2]))
