"""The study's tables (pandas DataFrames, SI units in the column names) and the published values.

Each table keeps a ``source`` column: the file its numbers were read from (the
assessment's summary.json, a device YAML, a hydro database, a bag or a run's
NetCDF), so every number in the report can be traced.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import xarray as xr

from ..design import STUDY_DESIGNS

#: the study's Table 4-4: capture factor [%], incident wave power [kW], absorbed power [kW]
STUDY_TABLE_4_4 = {"Nowshahr": (62.99, 5376.66, 3358.76), "Anzali": (48.84, 4471.66, 2183.96),
                   "Amirabad": (42.17, 4116.66, 1735.98)}
#: what the study used for all three flaps (besides the widths and heights of STUDY_DESIGNS)
STUDY_DEVICE = {"thickness": 1.8, "base": (18.0, 1.8, 1.8), "hinge_height": 2.0, "pitch_inertia": 1.85e6,
                "mass": 127000.0, "damping": 12000.0}

#: the study's quoted maxima (paper lines 364, 383, 419, 474), per port (Nowshahr, Anzali, Amirabad);
#: a single value is the largest of the three ports. (dataset variable, sign: +1 crest / wave-ward
#: push, -1 trough / return, 0 either), label, unit, scale from SI, paper line, values
STUDY_MAXIMA = (
    ("force_surge_radiation", 0, "radiation damping force (surge)", "MN", 1e-6, 364, (1.42,)),
    ("torque_radiation", 0, "radiation damping torque (pitch)", "MN m", 1e-6, 364, (1.29,)),
    ("force_surge_added_mass", 0, "added-mass force (surge)", "MN", 1e-6, 383, (1.1,)),
    ("torque_added_mass", 0, "added-mass torque (pitch)", "MN m", 1e-6, 383, (5.55,)),
    ("torque_total", 1, "total torque, wave crest", "kN m", 1e-3, 419, (832.0, 630.0, 621.0)),
    ("torque_total", -1, "total torque, return (trough)", "kN m", 1e-3, 419, (881.0, 598.0, 588.0)),
    ("surge_top", 1, "flap top surge, crest", "m", 1.0, 474, (2.624, 1.78, 1.64)),
    ("surge_top", -1, "flap top surge, trough", "m", 1.0, 474, (2.96, 2.12, 2.04)),
    ("pitch", 1, "rotation, crest", "rad", 1.0, 474, (0.54, 0.34, 0.32)),
    ("pitch", -1, "rotation, trough", "rad", 1.0, 474, (0.619, 0.42, 0.4)),
    ("pitch_rate", 0, "rotation rate", "rad/s", 1.0, 474, (0.025, 0.02, 0.021)),
)
STUDY_MAXIMA_PORTS = ("Nowshahr", "Anzali", "Amirabad")

#: WEC-Sim's OSWEC example (WEC-Sim/WEC-Sim examples/OSWEC/wecSimInputFile.m) beside the study's
#: Table 4-2 and run settings: (quantity, unit, study value, paper line, key in the WEC-Sim device
#: file or None, WEC-Sim value when not a device-file entry)
WECSIM_EXAMPLE = (
    ("PTO damping", "N m s/rad (both print 'Nsm/rad')", 12000.0, 280, "pto.damping", None),
    ("flap mass", "kg", 127000.0, 281, "mass.mass", None),
    ("pitch inertia", "kg m^2", 1.85e6, 279, "mass.pitch_inertia_cog", None),
    ("centre of gravity", "m (z)", -3.9, 282, "mass.cog_z", None),
    ("hinge above the bed", "m", 2.0, 278, "flap.hinge_height", None),
    ("flap thickness", "m", 1.8, 273, "flap.thickness", None),
    ("flap width (Anzali's; WEC-Sim's only one)", "m", 18.0, 270, "flap.width", None),
    ("base width", "m", 18.0, 274, "base.width", None),
    ("base thickness", "m", 1.8, 276, "base.length", None),
    ("base height", "m", 1.8, 277, "base.height", None),
    ("run time", "s", 400.0, 455, None, 400.0),
    ("ramp time", "s", 100.0, 217, None, 100.0),
    ("time step", "s", 0.1, 455, None, 0.1),
)


@dataclass(frozen=True)
class CaseData:
    """One twin run as the study reads it back: time series, power figures and their file."""

    port: str
    case: str
    law: str
    dataset: xr.Dataset     # time series (chain.SimulationResult.dataset form)
    summary: dict           # RunSummary.to_dict() form
    source: Path            # bag folder, or the run's NetCDF when no bag was recorded
    provenance: dict        # the bag's provenance record (git commit, hydro hash, ...); {} without a bag


def read_case(case) -> CaseData:
    """A :class:`~oswec_ros.study.pipeline.TwinCase` read back from its bag (or its NetCDF)."""
    if case.uses_bag:
        from ..record import Bag
        from ..record.summary import load_run

        bag = Bag(case.bag)
        result = load_run(bag).record.result()
        dataset, summary, provenance = result.dataset, result.summary.to_dict(), bag.provenance
    else:
        with xr.open_dataset(case.netcdf) as ds:
            dataset = ds.load()
        summary, provenance = json.loads(Path(case.summary_json).read_text())["run"], {}
    return CaseData(case.port, case.case, case.law, dataset, summary, case.source, provenance)


#: figures compared between a bag and its live run (the bag lacks the run's final state, which
#: flap_dynamics computes but does not publish, so the window differs by one step)
LIVE_COMPARED = ("mean_power", "capture_factor", "energy_flux", "incident_power")


def bag_vs_live(c: CaseData, run) -> float:
    """Largest relative difference [-] of :data:`LIVE_COMPARED` between the study's figures and the
    live run's (flap_dynamics' own summary); 0 when the numbers come from the live run's NetCDF."""
    live = run.live_summary["run"]
    return max(abs(c.summary[k] - live[k]) / abs(live[k]) for k in LIVE_COMPARED if live[k])


def provenance_table(cases: list[CaseData], runs: list, hydro: dict) -> pd.DataFrame:
    """Per run: its source file, how it compares with the live run, and what its bag says produced
    it (commit, seed, hydro hash)."""
    out = []
    for c, run in zip(cases, runs):
        p = c.provenance
        out.append({"port": c.port, "case": c.case, "source": c.source.name,
                    "bag vs live run [%]": 100 * bag_vs_live(c, run),
                    "note": f"bag {run.bag.name} unusable: {run.bag_problem}" if run.bag_problem else "",
                    "git commit": p.get("git_commit", "")[:12] + (" (dirty)" if p.get("git_dirty") == "true" else ""),
                    "seed": p.get("seed", ""), "hydro hash": p.get("hydro_hash", "")[:16],
                    "hydro file": Path(hydro[c.port].meta["path"]).name,
                    "hash matches": p.get("hydro_hash") == hydro[c.port].meta["hash"] if p else ""})
    return pd.DataFrame(out)


def site_table(result) -> pd.DataFrame:
    """Point, depth, Hs, Te, Tp, J of each port's chosen point (the assessment's record means)."""
    rows = result.site_summary.set_index("port")
    out = []
    for port in result.config.ports:
        r = rows.loc[port]
        out.append({"port": port, "point": r["point_id"], "lon [deg]": r["lon"], "lat [deg]": r["lat"],
                    "depth [m]": r["depth"], "Hm0 [m]": r["Hm0"], "Te [s]": r["Te"], "Tp [s]": r["Tp"],
                    "J [kW/m]": r["J"] / 1e3, "records used": int(r["n_used"]),
                    "source": str(result.assessment_json)})
    return pd.DataFrame(out)


def design_table(result) -> pd.DataFrame:
    """Each port's design beside the study's (Table 4-2 and the common device values)."""
    out = []
    for port in result.config.ports:
        d, h = result.designs[port].device, result.hydro[port]
        sw, sh = STUDY_DESIGNS.get(port, (float("nan"), float("nan")))
        out.append({
            "port": port, "width [m]": d.flap.width, "study width [m]": sw,
            "height [m]": d.flap_height, "study height [m]": sh,
            "thickness [m]": d.flap.thickness, "study thickness [m]": STUDY_DEVICE["thickness"],
            "base W x L x H [m]": f"{d.base.width:g} x {d.base.length:g} x {d.base.height:g}",
            "study base [m]": " x ".join(f"{v:g}" for v in STUDY_DEVICE["base"]),
            "hinge above bed [m]": d.flap.hinge_height, "study hinge [m]": STUDY_DEVICE["hinge_height"],
            "mass [kg]": d.mass.mass, "study mass [kg]": STUDY_DEVICE["mass"],
            "pitch inertia (cog) [kg m^2]": d.mass.pitch_inertia_cog,
            "study pitch inertia [kg m^2]": STUDY_DEVICE["pitch_inertia"],
            "natural period [s]": h.natural_period,
            "optimal passive damping [N m s/rad]": result.designs[port].chosen.damping,
            "study damping [N m s/rad]": STUDY_DEVICE["damping"],
            "device file": str(result.device_files[port]), "hydro file": str(h.meta["path"])})
    return pd.DataFrame(out)


def power_table(cases: list[CaseData]) -> pd.DataFrame:
    """Capture factor, incident and absorbed power of every twin run, beside Table 4-4."""
    out = []
    for c in cases:
        s = c.summary
        study = STUDY_TABLE_4_4.get(c.port, (float("nan"),) * 3)
        out.append({"port": c.port, "case": c.case, "PTO damping [N m s/rad]": s["pto_gains"]["damping"],
                    "capture factor [%]": 100 * s["capture_factor"],
                    "capture factor, mean of P(t)/(J W) [%]": 100 * s["capture_factor_series_mean"],
                    "incident power [kW]": s["incident_power"] / 1e3,
                    "absorbed power [kW]": s["mean_power"] / 1e3, "J [kW/m]": s["energy_flux"] / 1e3,
                    "study capture factor [%]": study[0], "study incident power [kW]": study[1],
                    "study absorbed power [kW]": study[2], "source": str(c.source)})
    return pd.DataFrame(out)


def _extreme(values, sign: int) -> float:
    """Largest push (sign +1), largest return as a magnitude (-1) or largest magnitude (0)."""
    return float(values.max() if sign > 0 else -values.min() if sign < 0 else abs(values).max())


def maxima_table(cases: list[CaseData]) -> pd.DataFrame:
    """The study's quoted maxima (:data:`STUDY_MAXIMA`) beside each twin run's over the whole run
    (ramp included, as the study's figures), one row per quantity and port, one column per PTO case."""
    out = []
    for name, sign, label, unit, scale, line, values in STUDY_MAXIMA:
        for i, port in enumerate(STUDY_MAXIMA_PORTS):
            runs = [c for c in cases if c.port == port]
            if not runs:
                continue
            row = {"quantity": f"{label} [{unit}]", "port": port, "paper line": line,
                   "paper": values[i] if len(values) > 1 else (values[0] if i == 0 else float("nan"))}
            row.update({f"twin, {c.case}": scale * _extreme(c.dataset[name].values, sign) for c in runs})
            out.append(row)
    return pd.DataFrame(out)


def wecsim_table(device_file: Path) -> pd.DataFrame:
    """The study's Table 4-2 and run settings beside WEC-Sim's OSWEC example (:data:`WECSIM_EXAMPLE`),
    the device values read from ``device_file`` (config/devices/wecsim_oswec.yaml)."""
    from ..config import load_device

    device = load_device(device_file)
    out = []
    for quantity, unit, study, line, key, value in WECSIM_EXAMPLE:
        if key is not None:
            part, field = key.split(".")
            value = getattr(getattr(device, part), field)
        out.append({"quantity": quantity, "unit": unit, "study (Table 4-2 / text)": study,
                    "paper line": line, "WEC-Sim OSWEC example": value,
                    "same": "yes" if abs(value - study) <= 0.01 * abs(study) else "no"})
    return pd.DataFrame(out)


def ranking(power: pd.DataFrame, column: str = "capture factor [%]") -> dict[str, list[str]]:
    """Ports ranked by ``column`` (highest first), per PTO case."""
    return {case: rows.sort_values(column, ascending=False)["port"].tolist()
            for case, rows in power.groupby("case", sort=False)}


def study_ranking(column: int = 0) -> list[str]:
    """The study's ranking by capture factor (``column`` 0), incident (1) or absorbed power (2)."""
    return sorted(STUDY_TABLE_4_4, key=lambda p: -STUDY_TABLE_4_4[p][column])


def width_effect(sweep: pd.DataFrame) -> pd.DataFrame:
    """Capture factor [%] per width (rows) and port/case (columns), from the headless sweep."""
    table = sweep.assign(cf=100 * sweep["capture_factor"]).pivot_table(
        index="width", columns=["case", "port"], values="cf", sort=False)
    table.columns = [f"{case} {port} [%]" for case, port in table.columns]
    return table.reset_index().rename(columns={"width": "width [m]"})


def _cell(value, floatfmt: str) -> str:
    if isinstance(value, float):
        if value != value:
            return ""
        if 1e4 <= abs(value) < 1e12:  # large values in full, rounded as floatfmt says: 17,890,000
            return f"{float(format(value, floatfmt)):,.0f}"
        return format(value, floatfmt)
    return str(value).replace("|", "\\|")


def by_quantity(table: pd.DataFrame, key: str = "port") -> pd.DataFrame:
    """``table`` turned so that each row is a quantity and each column one ``key`` value."""
    turned = table.set_index(key).T
    turned.columns = list(turned.columns)
    return turned.rename_axis("quantity").reset_index()


def to_markdown(table: pd.DataFrame, floatfmt: str = ".4g") -> str:
    """A Markdown pipe table of ``table`` (floats formatted with ``floatfmt``, NaN left blank)."""
    lines = ["| " + " | ".join(map(str, table.columns)) + " |",
             "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(_cell(v, floatfmt) for v in row) + " |"
              for row in table.itertuples(index=False)]
    return "\n".join(lines)
