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
