"""The study's report: ``report.md`` with PNG figures, and ``results.json`` (the same numbers, for machines).

Every number of the report is read back from a file that the report names:
the twin runs from their bags (the recorder's MCAP, through
:func:`oswec_ros.record.summary.load_run`, i.e. the live run's own summary
code) or, without a recorder, from the flap_dynamics node's NetCDF; the
designs from the device YAMLs and hydro databases; the site table from the
assessment's summary.json; the width sweep from its hydro databases.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..config import CONFIG_DIR, REPO_ROOT
from ..design import STUDY_DESIGNS
from . import figures, tables
from .tables import STUDY_DEVICE, STUDY_MAXIMA, STUDY_MAXIMA_PORTS, STUDY_TABLE_4_4, CaseData, to_markdown

RANKING_PREFIX = "**Ranking by capture factor"
WECSIM_DEVICE = CONFIG_DIR / "devices" / "wecsim_oswec.yaml"


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` wrote."""

    markdown: Path
    results_json: Path
    figures: list[Path]
    ranking: dict         # case -> ports, highest capture factor first
    power: pd.DataFrame


def _case(cases: list[CaseData], port: str, law: str) -> CaseData | None:
    return next((c for c in cases if c.port == port and c.law == law), None)


def _rms_after_ramp(c: CaseData, name: str) -> float:
    ds = c.dataset
    sel = ds["time"].values >= c.summary["window_start"]
    return float(np.sqrt(np.mean(ds[name].values[sel] ** 2)))


def damping_account(cases: list[CaseData]) -> list[str]:
    """Why no damper case (the study's 12000, and 1.2e7 for the '12000 kN m s/rad' reading) can give
    the study's capture factors in linear theory, with this run's numbers."""
    lines = []
    for port in dict.fromkeys(c.port for c in cases):
        best = _case(cases, port, "optimal_passive")
        if best is None or port not in STUDY_TABLE_4_4:
            continue
        cf, _, absorbed = STUDY_TABLE_4_4[port]
        c_o, p_o = best.summary["pto_gains"]["damping"], best.summary["mean_power"]
        cf_o = 100 * best.summary["capture_factor"]
        reach = (f"so no constant damping gives the study's {cf:g} %" if cf_o < cf else
                 f"so the study's {cf:g} % is within reach, but not its {absorbed:g} kW: that takes Table 4-4's "
                 "incident power (below)")
        parts = [f"- **{port}**: the optimal passive damping in this sea state is {c_o:.4g} N m s/rad; with it the "
                 f"flap absorbs {p_o / 1e3:.4g} kW ({cf_o:.3g} %), the most any constant damping absorbs in "
                 f"linear theory, {reach}."]
        for study in (c for c in cases if c.port == port and c.law == "damper"):
            c_s, p_s = study.summary["pto_gains"]["damping"], study.summary["mean_power"]
            parts.append(
                f"With {c_s:.4g} N m s/rad (case `{study.case}`, {c_s / c_o:.2g} of the optimum) it absorbs "
                f"{p_s / 1e3:.4g} kW (capture factor {100 * study.summary['capture_factor']:.3g} %, "
                f"{p_s / p_o:.2g} of the optimum's); absorbing the study's {absorbed:g} kW through {c_s:.4g} would "
                f"take an rms pitch rate of {math.sqrt(absorbed * 1e3 / c_s):.3g} rad/s, the twin's is "
                f"{_rms_after_ramp(study, 'pitch_rate'):.3g} rad/s.")
        lines.append(" ".join(parts))
    return lines


def _paper_maxima(name: str, sign: int) -> tuple:
    return next(m[6] for m in STUDY_MAXIMA if m[0] == name and m[1] == sign)


def quoted_rates_account(cases: list[CaseData]) -> list[str]:
    """What the study's own rotation rates (paper line 474) give through each damper case: P = c rate^2,
    an upper bound (the peak rate held all the time), beside Table 4-4's absorbed power."""
    dampings = sorted({c.summary["pto_gains"]["damping"] for c in cases if c.law == "damper"})
    rates = dict(zip(STUDY_MAXIMA_PORTS, _paper_maxima("pitch_rate", 0)))
    rotation = dict(zip(STUDY_MAXIMA_PORTS, _paper_maxima("pitch", -1)))
    lines = []
    for port, rate in rates.items():
        if port not in STUDY_TABLE_4_4:
            continue
        absorbed = STUDY_TABLE_4_4[port][2]
        powers = "; ".join(f"c = {c:.4g} N m s/rad: P = c rate^2 = {c * rate ** 2 / 1e3:.3g} kW, "
                           f"{c * rate ** 2 / (absorbed * 1e3):.2g} of the {absorbed:g} kW" for c in dampings)
        omega_p = 2 * math.pi / 4.0
        lines.append(f"- {port}: the paper's rotation rate {rate:g} rad/s (line 474): {powers}. Its own maximum "
                     f"rotation {rotation[port]:g} rad at the ~4 s peak period (line 217) implies a rate near "
                     f"w theta = {omega_p * rotation[port]:.2g} rad/s, {omega_p * rotation[port] / rate:.0f} times "
                     "the rate it quotes.")
    return lines


def study_consistency() -> list[str]:
    """What the study's own Table 4-4 implies (incident power per metre, ratio of its columns)."""
    lines = []
    for port, (cf, incident, absorbed) in STUDY_TABLE_4_4.items():
        width = STUDY_DESIGNS[port][0]
        ratio = 100 * absorbed / incident
        note = "consistent" if abs(ratio - cf) < 0.05 else f"not the {cf:g} % it states"
        lines.append(f"- {port}: {incident:g} kW over {width:g} m is J = {incident / width:.1f} kW/m; "
                     f"absorbed / incident = {ratio:.2f} % ({note}).")
    return lines


def _units_note() -> str:
    """What Table 4-4 would mean if its 'kW' were W (a guess the study does not support or exclude)."""
    port = "Nowshahr"
    cf, incident, absorbed = STUDY_TABLE_4_4[port]
    c = STUDY_DEVICE["damping"]
    return (f"Were the table's kW in fact W, {port}'s flux would be {incident / STUDY_DESIGNS[port][0]:.3g} W/m "
            f"(a calm sea) and its {absorbed:g} W through {c:g} N m s/rad an rms pitch rate of "
            f"{math.sqrt(absorbed / c):.2g} rad/s: both physically possible. "
            "The study does not say so, and a flap absorbing 63 % with 3e-4 of the optimal damping is still "
            "impossible in linear theory, so the values are compared as printed.")


def width_account(sweep: pd.DataFrame) -> list[str]:
    lines = []
    for (case, port), rows in sweep.groupby(["case", "port"], sort=False):
        rows = rows.sort_values("width")
        first, last = rows.iloc[0], rows.iloc[-1]
        change = last["capture_factor"] / first["capture_factor"] - 1
        lines.append(f"- {port}, case `{case}`: {100 * first['capture_factor']:.3g} % at {first['width']:g} m, "
                     f"{100 * last['capture_factor']:.3g} % at {last['width']:g} m ({100 * change:+.1f} %); absorbed "
                     f"power {first['mean_power'] / 1e3:.4g} -> {last['mean_power'] / 1e3:.4g} kW; natural period "
                     f"{first['natural_period']:.2f} -> {last['natural_period']:.2f} s.")
    return lines


#: the project's reading of the paper's sizing and wave-height rules (also README and docs/site.md)
HEIGHT_RULE = ("**Height rule (the project's reading of the paper).** The flap height is the depth plus a 1 m "
               "freeboard (paper line 236), measured from the rotation point (the heading of Table 4-2's "
               "height column, line 268), with the hinge 2 m above the bed (line 278): H = depth - 2 + 1 m, "
               "which gives Table 4-2's 7.2, 8.7 and 7.0 m (lines 269-271) at depths of 8.2, 9.7 and 8.0 m. "
               "The flap starts at its hinge, 0.2 m over the 1.8 m base (line 277).")
HS_METHOD = ("**Hs per input type** (`oswec_ros.site.assess`). For individual wave heights the paper's rule: "
             "Hrms = sqrt(mean H^2), Hs = sqrt(2) Hrms (lines 174-178); for spectral inputs (Hm0 given per "
             "record) the mean of the records' Hm0.")


def _section(title: str, *body: str) -> str:
    return "\n\n".join([f"## {title}", *[b for b in body if b]])


def _figure(path: Path, out_dir: Path, caption: str) -> str:
    return f"![{caption}]({path.relative_to(out_dir).as_posix()})\n\n*{caption}*"


def _rejected(runs) -> str:
    lines = [f"- `{bag}`: {problem}" for run in runs for bag, problem in run.rejected_bags]
    return ("Runs rejected (and repeated) because of faults or a bag that missed messages:\n"
            + "\n".join(lines)) if lines else ""


def _close_calls(power: pd.DataFrame, tolerance: float = 0.01) -> str:
    """Neighbours in a ranking whose capture factors differ by less than ``tolerance`` (relative)."""
    notes = []
    for case, rows in power.groupby("case", sort=False):
        rows = rows.sort_values("capture factor [%]", ascending=False).to_dict("records")
        for a, b in zip(rows, rows[1:]):
            gap = 1 - b["capture factor [%]"] / a["capture factor [%]"]
            if gap < tolerance:
                notes.append(f"case `{case}`: {a['port']} ({a['capture factor [%]']:.4g} %) and {b['port']} "
                             f"({b['capture factor [%]']:.4g} %) differ by only {100 * gap:.2g} % of the value: "
                             "a tie within this model's accuracy (mesh, one 300 s realisation of the sea)")
    return ("Close calls: " + "; ".join(notes) + ".") if notes else ""


def _ranking_lines(ranking: dict) -> list[str]:
    return [f"{RANKING_PREFIX}, PTO case `{case}`:** " + " > ".join(ports) for case, ports in ranking.items()]


def _json_rows(table: pd.DataFrame) -> list[dict]:
    return json.loads(table.to_json(orient="records", double_precision=10))


def write_report(result, out_dir: Path | None = None) -> Report:
    """Read every run back, make the tables and figures, write report.md and results.json."""
    out_dir = Path(out_dir or result.out_dir)
    cfg = result.config
    cases = [tables.read_case(c) for c in result.runs]
    site, design = tables.site_table(result), tables.design_table(result)
    power = tables.power_table(cases)
    ranking = tables.ranking(power)
    power_ranking = tables.ranking(power, "absorbed power [kW]")
    width = tables.width_effect(result.width_sweep)
    provenance = tables.provenance_table(cases, result.runs, result.hydro)
    maxima = tables.maxima_table(cases)

    fig_dir = out_dir / "figures"
    run_figs = [figures.run_figure(c.dataset, f"{c.port}, PTO case '{c.case}' "
                                   f"({c.summary['pto_gains']['damping']:,.0f} N m s/rad) - {c.source.name}",
                                   fig_dir / f"{c.port.lower()}-{c.case}.png", c.summary["window_start"])
                for c in cases]
    width_fig = figures.width_figure(result.width_sweep, fig_dir / "width_sweep.png",
                                     {p: STUDY_DESIGNS[p][0] for p in cfg.ports if p in STUDY_DESIGNS})
    ports_fig = figures.ports_figure(power, fig_dir / "capture_factor_ports.png")

    data_note = ("**The hindcast is SYNTHETIC demonstration data** (`data/demo/`, labelled so in the file): "
                 "the study's SWAN hindcast is not public, so the sea states, and every power figure below, are "
                 "those of the synthetic data, not of the real ports." if result.synthetic else
                 f"Hindcast: `{cfg.hindcast}`.")
    r = cfg.runs
    cases_text = ", ".join(f"`{c.name}` ({c.law}" + (f" {c.damping:g} N m s/rad)" if c.law == "damper" else ")")
                           for c in cfg.pto_cases)
    how = (f"Study `{cfg.name}` ({cfg.description or 'no description'}). Pipeline: site assessment of "
           f"`{cfg.hindcast.name}` -> each port's chosen point (its most energetic one) -> flap design per port "
           f"(`oswec_ros.design`, criterion `{cfg.design.criterion}`) -> BEM per design (Capytaine, panels "
           f"{cfg.bem.panel_size:g} m, {cfg.bem.n_omega} frequencies {cfg.bem.omega_min:g}-{cfg.bem.omega_max:g} "
           f"rad/s, cached) -> twin runs through the ROS 2 nodes (sea_state, pto_controller, flap_dynamics"
           f"{', recorder' if any(c.bag for c in result.runs) else ''}; {r.mode}) -> this report.\n\n"
           f"Representative sea state of each port: a {cfg.sea_state.spectrum.upper()} spectrum with the record-mean "
           f"Hm0 and Tp of its chosen point (the sea state its flap is designed for), "
           f"{cfg.sea_state.n_components} components, seed {cfg.sea_state.seed}. Runs: {r.duration:g} s, ramp "
           f"{r.ramp_time:g} s, dt {r.dt:g} s; PTO cases {cases_text}. Power figures are means over "
           f"{r.ramp_time:g}-{r.duration:g} s (after the ramp).")
    sources = "\n".join(f"- {c.port} / `{c.case}`: `{c.source}`" for c in cases)
    power_cols = ["port", "case", "PTO damping [N m s/rad]", "capture factor [%]", "incident power [kW]",
                  "absorbed power [kW]", "study capture factor [%]", "study incident power [kW]",
                  "study absorbed power [kW]", "capture factor, mean of P(t)/(J W) [%]", "J [kW/m]"]
    design_cols = [c for c in design.columns if c not in ("device file", "hydro file")]
    study_order = " > ".join(tables.study_ranking())
    agree = [f"- case `{case}`: " + ("the same order as the study" if ports == tables.study_ranking()
                                      else "a different order from the study") for case, ports in ranking.items()]

    md = "\n\n".join([
        f"# Three-port OSWEC study: {', '.join(cfg.ports)}",
        data_note, how,
        _section("Sites: chosen point per port",
                 "Record means of the chosen (most energetic) point of each port box; J is the mean of the "
                 "records' energy fluxes in the point's depth (sea water, rho from the sites file), so it is "
                 "not the flux of the mean sea state (J grows with Hm0^2 Tp).",
                 to_markdown(site.drop(columns="source"), ".3f"), f"Source: `{result.assessment_json}`."),
        _section("Designs beside the study's",
                 HEIGHT_RULE, HS_METHOD,
                 f"Width from the `{cfg.design.criterion}` criterion of `oswec_ros.design`. Mass and inertia are "
                 "scaled from the WEC-Sim flap with the size (the study kept WEC-Sim's 127000 kg and 1.85e6 kg m^2 "
                 "for all three flaps); the base is the study's 18 x 1.8 x 1.8 m for every width.",
                 to_markdown(tables.by_quantity(design[design_cols]), ".4g"),
                 "\n".join(f"- {row['port']}: device `{row['device file']}`, hydro database `{row['hydro file']}`"
                           for row in design.to_dict("records"))),
        _section("Capture factor, incident and absorbed power beside the study's Table 4-4",
                 to_markdown(power[power_cols], ".4g"), "Sources (each run's bag; its NetCDF where it has no usable bag, see Provenance):\n"
                 + sources, _figure(ports_fig, out_dir, "capture factor per port and PTO case, and the study's")),
        _section("Ranking of the ports",
                 "\n\n".join(_ranking_lines(ranking)), _close_calls(power),
                 "By absorbed power: " + "; ".join(f"`{k}`: {' > '.join(v)}" for k, v in power_ranking.items()),
                 f"The study's ranking (Table 4-4, capture factor and powers alike): {study_order}.",
                 "\n".join(agree),
                 "The synthetic hindcast's split of wave height between the ports is an assumption "
                 "(docs/site.md), so with it this ranking says nothing about the real ports; it shows what the "
                 "pipeline gives for the sea states it was handed." if result.synthetic else ""),
        _section("Why the numbers differ from the study's",
                 "**Damping.** The study's PTO damping cannot give its capture factors in linear theory:",
                 "\n".join(damping_account(cases)),
                 "**The paper's own rotation rates.** The '12000 kN m s/rad' reading of Table 4-2's unit "
                 "(1.2e7 N m s/rad, case `study-kilo` where configured) is close enough to these flaps' optimum to "
                 "give capture factors of the study's order, but it cannot give Table 4-4's powers: through it, "
                 "the rotation rates the paper quotes give a few kW, not MW, and Table 4-4's incident powers "
                 "imply fluxes far above the sea's (below):",
                 "\n".join(quoted_rates_account(cases)),
                 "**Incident power.** The study's Table 4-4 implies an incident energy flux far above the "
                 "southern Caspian's (means of 2-5 kW/m, at most ~18.5 kW/m in the stormiest month, "
                 "see docs/site.md):",
                 "\n".join(study_consistency()),
                 _units_note(),
                 "**Definitions.** Here the capture factor is the mean absorbed power after the ramp over "
                 "J W, with J the energy flux of the run's sea state in the design depth (finite-depth group "
                 "velocity, the hydro database's rho) and W the flap width. The study also plotted P(t) / (J W) "
                 "per time step; its mean over the whole run (ramp included) is the column "
                 "'capture factor, mean of P(t)/(J W)'.",
                 "**Data and designs.** The sea states come from the hindcast above (synthetic unless stated), "
                 "not the study's SWAN hindcast; the flaps' masses and inertias are scaled with their size "
                 "instead of the study's fixed WEC-Sim values; the base differs as stated above; the BEM is "
                 "Capytaine's with the base modelled, at the resolution given above."),
        _section("The study's parameters are WEC-Sim's OSWEC example",
                 "Table 4-2's common values and the run settings beside WEC-Sim's OSWEC example "
                 "(WEC-Sim/WEC-Sim `examples/OSWEC/wecSimInputFile.m`: `pto(1).damping = 12000; % PTO Damping "
                 "Coeff [Nsm/rad]`, the unit the paper prints). The WEC-Sim device values are read from "
                 f"`{WECSIM_DEVICE.relative_to(REPO_ROOT)}`. 12000 N m s/rad is the damping WEC-Sim ships for its "
                 "own 18 m flap in 10.9 m of water (T = 8 s waves), not a value tuned to the Caspian flaps.",
                 to_markdown(tables.wecsim_table(WECSIM_DEVICE), ".4g")),
        _section("The paper's quoted maxima beside the twin's",
                 "The maxima the paper quotes in its text (line in the 'paper line' column; where it gives one "
                 "value, the largest of the ports) beside each twin run's over the whole run, ramp included: "
                 "crest = the largest value towards +x (the wave's direction), trough/return = the largest "
                 "towards -x, otherwise the largest magnitude. Sources: the runs' bags, as above.",
                 to_markdown(maxima, ".3g")),
        _section("Effect of flap width (18-23 m) on capture factor",
                 "Headless chain runs (`oswec_ros.chain.simulate`, the same solver as the twin's flap_dynamics "
                 "node, no ROS), the same sea state and PTO cases as the twin runs, at each port's design depth; "
                 f"BEM panels {cfg.width_sweep.bem.panel_size:g} m, {cfg.width_sweep.bem.n_omega} frequencies. "
                 "Mass and inertia scale with the width (`oswec_ros.design.flap_device`).",
                 to_markdown(width, ".4g"), "\n".join(width_account(result.width_sweep)),
                 _figure(width_fig, out_dir, "capture factor against flap width"),
                 "Hydro databases: " + ", ".join(f"`{Path(p).name}`"
                                                 for p in dict.fromkeys(result.width_sweep["hydro_file"]))
                 + f" in `{result.hydro_cache}`."),
        _section("Provenance",
                 "Each bag keeps its run's provenance as MCAP metadata (params file, device, git commit, seed, "
                 "hydro database hash, package versions); the hash is checked against the design's database. "
                 "'bag vs live run' is the largest relative difference of the mean power, capture factor, J and "
                 "incident power between the bag's figures and the flap_dynamics node's own summary "
                 "(`runs/<run>/summary.json`); the bag holds every published step, so it is zero to round-off.",
                 to_markdown(provenance, ".3g"), _rejected(result.runs),
                 f"Hydro cache: `{result.hydro_cache}`. Wall time per step: "
                 + ", ".join(f"{k} {v:.0f} s" for k, v in result.timings.items()) + "."),
        _section("Time series per port (the study's figures)",
                 *[_figure(f, out_dir, f"{c.port}, PTO case '{c.case}': from `{c.source.name}`")
                   for f, c in zip(run_figs, cases)]),
    ]) + "\n"
    md_path = out_dir / "report.md"
    md_path.write_text(md)
    results = {"study": cfg.name, "synthetic": result.synthetic, "ranking": ranking,
               "ranking_by_absorbed_power": power_ranking, "study_ranking": tables.study_ranking(),
               "sites": _json_rows(site), "designs": _json_rows(design), "power": _json_rows(power),
               "width_sweep": _json_rows(result.width_sweep), "provenance": _json_rows(provenance),
               "study_table_4_4": STUDY_TABLE_4_4, "maxima": _json_rows(maxima),
               "wecsim_example": _json_rows(tables.wecsim_table(WECSIM_DEVICE)),
               "study_device": STUDY_DEVICE, "timings_s": result.timings}
    json_path = out_dir / "results.json"
    json_path.write_text(json.dumps(results, indent=2, default=str))
    return Report(md_path, json_path, [*run_figs, width_fig, ports_fig], ranking, power)
