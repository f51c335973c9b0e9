"""The three-port study end to end on the reduced configuration (config/study/ci.yaml).

One `oswec study` run (coarse BEM, 40 s twin runs through the ROS 2 nodes, recorded to bags)
feeds the tests: every table and figure is there, the ranking in the report is the one
recomputed from the bags, the twin runs are the headless core's runs of the stated sea
states, and the optimal passive case beats the study's damping at every port.
"""

import json
import re
from pathlib import Path

import matplotlib.image
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

from oswec_ros.commands.study import register
from oswec_ros.config import ConfigError, load_device
from oswec_ros.study import load_study_config
from oswec_ros.study.report import RANKING_PREFIX
from oswec_ros.study.tables import STUDY_TABLE_4_4, ranking, study_ranking

REPO = Path(__file__).resolve().parents[1]
CI_CONFIG = REPO / "config" / "study" / "ci.yaml"
FULL_CONFIG = REPO / "config" / "study" / "caspian.yaml"
PORTS = ["Nowshahr", "Anzali", "Amirabad"]


def _app() -> typer.Typer:
    app = typer.Typer()
    register(app)
    app.command("noop")(lambda: None)  # a second command, so `study` stays a named subcommand
    return app


@pytest.fixture(scope="module")
def study_run(tmp_path_factory):
    """`oswec study` on the reduced configuration, into temporary output, cache and bag folders."""
    root = tmp_path_factory.mktemp("study")
    out, bags = root / "report", root / "bags"
    result = CliRunner().invoke(_app(), ["study", "--config", str(CI_CONFIG), "--out", str(out),
                                         "--hydro-cache", str(root / "hydro"), "--bags", str(bags),
                                         "--no-progress"])
    assert result.exit_code == 0, result.output + repr(result.exception)
    return {"out": out, "bags": bags, "cache": root / "hydro", "output": result.output,
            "results": json.loads((out / "results.json").read_text()),
            "report": (out / "report.md").read_text()}


# ------------------------------------------------------------- the run
@pytest.mark.ros
def test_report_has_every_table_and_figure(study_run):
    report = study_run["report"]
    for title in ("Sites: chosen point per port", "Designs beside the study's",
                  "beside the study's Table 4-4", "Ranking of the ports", "Why the numbers differ",
                  "Effect of flap width (18-23 m)", "Time series per port",
                  "The study's parameters are WEC-Sim's OSWEC example", "The paper's quoted maxima beside the twin's",
                  "Height rule (the project's reading of the paper)", "Hs per input type",
                  "The paper's own rotation rates"):
        assert title in report, title
    for port in PORTS:  # a row of the site table, three of the power table, a column of the design table
        assert report.count(f"| {port} |") >= 4, port
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", report)
    assert len(figures) == 3 * 3 + 2  # per port and PTO case, the width sweep, the ports' capture factors
    for rel in figures:
        path = study_run["out"] / rel
        assert path.stat().st_size > 10_000, rel
        pixels = matplotlib.image.imread(path)
        assert pixels.shape[0] > 300 and pixels.shape[1] > 500 and pixels.std() > 0.05, rel


def _run_dir(study_run, row) -> Path:
    """The run folder (params, logs, live summary) of a power-table row."""
    source = Path(row["source"])
    return study_run["out"] / "runs" / source.name if source.is_dir() else source.parent


def _source_capture_factor(row) -> float:
    """Capture factor recomputed from the row's source alone: its bag, else the run's NetCDF."""
    from oswec_ros.record import Bag
    from oswec_ros.record.summary import bag_summary

    source = Path(row["source"])
    if source.is_dir():
        return bag_summary(Bag(source)).run.power.capture_factor
    with xr.open_dataset(source) as ds:
        return float(ds.attrs["capture_factor"])


@pytest.mark.ros
def test_every_twin_run_is_a_complete_bag(study_run):
    from oswec_ros.record import Bag

    power = study_run["results"]["power"]
    assert {(r["port"], r["case"]) for r in power} == {(p, c) for p in PORTS
                                                          for c in ("study", "study-kilo", "optimal")}
    provenance = {(p["port"], p["case"]): p for p in study_run["results"]["provenance"]}
    for row in power:
        assert row["source"] in study_run["report"]
        prov = provenance[row["port"], row["case"]]
        if not Path(row["source"]).is_dir():  # the recorder failed even after the retries: said why
            assert "unusable" in prov["note"] and prov["note"] in study_run["report"]
            continue
        bag = Bag(row["source"])
        assert Path(row["source"]).parent == study_run["bags"] and bag.finished
        counts = bag.message_counts()  # flap_dynamics publishes steps 0 .. n
        assert counts["/flap_state"] == 401 and counts["/wave_spectrum"] == 1, counts
        # each bag names the hydro database its run used, and it is the design's
        assert prov["hash matches"] is True
        # the bag holds every step, so its figures are the live run's
        assert abs(prov["bag vs live run [%]"]) < 1e-6


@pytest.mark.ros
def test_ranking_in_the_report_is_the_one_recomputed_from_the_bags(study_run):
    import pandas as pd

    rows = [{"port": r["port"], "case": r["case"], "cf": _source_capture_factor(r)}
            for r in study_run["results"]["power"]]
    recomputed = ranking(pd.DataFrame(rows), "cf")
    in_report = {m.group(1): m.group(2).split(" > ")
                 for m in re.finditer(re.escape(RANKING_PREFIX) + r", PTO case `([^`]+)`:\*\* (.+)",
                                      study_run["report"])}
    assert in_report == recomputed == study_run["results"]["ranking"]
    assert sorted(recomputed["study"]) == sorted(PORTS)


@pytest.mark.ros
def test_twin_runs_are_the_headless_core_in_the_stated_sea_state(study_run):
    """An independent headless run (chain.simulate) of the device file and sea state the report
    names gives the live twin run's figures: the nodes got the right sea, device and PTO."""
    from oswec_ros.chain import simulate
    from oswec_ros.design import read_sea_state
    from oswec_ros.hydro import get_hydro
    from oswec_ros.pto import ImpedanceCommand
    from oswec_ros.study.pipeline import sea_wave

    cfg = load_study_config(CI_CONFIG)
    sea = read_sea_state(study_run["out"] / "site" / "summary.json", "Anzali")
    row = next(r for r in study_run["results"]["power"] if r["port"] == "Anzali" and r["case"] == "study")
    live = json.loads((_run_dir(study_run, row) / "summary.json").read_text())["run"]
    device = load_device(study_run["out"] / "devices" / "anzali.yaml")
    hydro = get_hydro(device, cache_dir=study_run["cache"])
    ref = simulate(hydro, sea_wave(cfg, sea, device.water_depth), ImpedanceCommand(damping=12000.0),
                   duration=cfg.runs.duration, dt=cfg.runs.dt).summary.power
    assert live["mean_power"] == pytest.approx(ref.mean_power, rel=1e-8)
    assert live["incident_power"] == pytest.approx(ref.incident_power, rel=1e-9)
    assert row["incident power [kW]"] == pytest.approx(ref.incident_power / 1e3, rel=1e-9)


@pytest.mark.ros
def test_optimal_passive_damping_absorbs_more_than_the_studys_at_every_port(study_run):
    power = {(r["port"], r["case"]): r for r in study_run["results"]["power"]}
    for port in PORTS:
        study, best = power[port, "study"], power[port, "optimal"]
        assert best["PTO damping [N m s/rad]"] > 1e3 * study["PTO damping [N m s/rad]"]
        assert best["absorbed power [kW]"] > 100 * study["absorbed power [kW]"]
        assert study["study capture factor [%]"] == STUDY_TABLE_4_4[port][0]


@pytest.mark.ros
def test_the_kilo_reading_of_the_damping_sits_between_the_studys_and_the_optimum(study_run):
    """1.2e7 N m s/rad ('12000 kN m s/rad') is below each flap's optimal damping, so it absorbs more than
    12000 and less than the optimum: a capture factor of the study's order, but a power far from
    Table 4-4's, and the report says by how much."""
    power = {(r["port"], r["case"]): r for r in study_run["results"]["power"]}
    for port in PORTS:
        study, kilo, best = power[port, "study"], power[port, "study-kilo"], power[port, "optimal"]
        assert kilo["PTO damping [N m s/rad]"] == 1.2e7 < best["PTO damping [N m s/rad]"]
        assert study["absorbed power [kW]"] < kilo["absorbed power [kW]"] < best["absorbed power [kW]"]
        assert kilo["absorbed power [kW]"] < 0.05 * STUDY_TABLE_4_4[port][2]
        assert "With 1.2e+07 N m s/rad (case `study-kilo`" in study_run["report"]


@pytest.mark.ros
def test_maxima_table_is_read_from_the_bags(study_run):
    """The twin's maxima beside the paper's (lines 364-474): each one recomputed from the run's bag."""
    from oswec_ros.record import Bag
    from oswec_ros.record.summary import load_run

    maxima = study_run["results"]["maxima"]
    power = {(r["port"], r["case"]): r for r in study_run["results"]["power"]}
    rate = next(m for m in maxima if m["quantity"] == "rotation rate [rad/s]" and m["port"] == "Nowshahr")
    trough = next(m for m in maxima if m["quantity"] == "rotation, trough [rad]" and m["port"] == "Anzali")
    assert (rate["paper"], rate["paper line"], trough["paper"]) == (0.025, 474, 0.42)
    for row, name, sign in ((rate, "pitch_rate", 0), (trough, "pitch", -1)):
        source = Path(power[row["port"], "study-kilo"]["source"])
        if not source.is_dir():
            continue  # no usable bag: the NetCDF was used (test_every_twin_run_is_a_complete_bag says why)
        values = load_run(Bag(source)).record.result().dataset[name].values
        expected = abs(values).max() if sign == 0 else -values.min()
        assert row["twin, study-kilo"] == pytest.approx(expected, rel=1e-9)  # results.json keeps 10 digits
    assert len(maxima) == 3 * 11  # 11 quantities x 3 ports (4 of them the paper gives once, for all)


@pytest.mark.ros
def test_width_sweep_and_summary(study_run):
    sweep = study_run["results"]["width_sweep"]
    assert {(r["port"], r["width"]) for r in sweep} == {(p, w) for p in PORTS for w in (18.0, 23.0)}
    for r in sweep:  # a wider flap of the same height pitches more slowly (more inertia, more added mass)
        if r["width"] == 23.0:
            narrow = next(s for s in sweep if s["port"] == r["port"] and s["width"] == 18.0)
            assert r["natural_period"] > narrow["natural_period"]
        assert Path(r["hydro_file"]).is_file()
    assert "SYNTHETIC" in study_run["output"] and "ranking by capture factor" in study_run["output"]


# ----------------------------------------------------- no ROS needed
def test_study_table_4_4_as_published():
    assert study_ranking() == ["Nowshahr", "Anzali", "Amirabad"]
    cf, incident, absorbed = STUDY_TABLE_4_4["Anzali"]
    assert 100 * absorbed / incident == pytest.approx(cf, abs=0.005)


def test_wecsim_example_table_is_the_studys_table_4_2():
    """Table 4-2's common values are WEC-Sim's OSWEC example's (read from its device file), except
    the base height (WEC-Sim's 1.5 m)."""
    from oswec_ros.study.report import WECSIM_DEVICE
    from oswec_ros.study.tables import wecsim_table

    table = wecsim_table(WECSIM_DEVICE).set_index("quantity")
    assert table.loc["PTO damping", "WEC-Sim OSWEC example"] == 12000.0 == table.loc["PTO damping", "study (Table 4-2 / text)"]
    assert table.loc["PTO damping", "paper line"] == 280 and table.loc["flap mass", "same"] == "yes"
    assert table.loc["base height", "WEC-Sim OSWEC example"] == 1.5 and table.loc["base height", "same"] == "no"
    assert set(table["same"]) == {"yes", "no"} and list(table["same"]).count("no") == 1


def test_the_papers_rotation_rates_give_kilowatts_through_the_kilo_damping():
    """P = c rate^2 with the paper's own rates (line 474): 1.2e7 x 0.025^2 = 7.5 kW at Nowshahr, 0.22 %
    of Table 4-4's 3358.76 kW; 12000 gives 7.5 W."""
    from types import SimpleNamespace

    from oswec_ros.study.report import quoted_rates_account

    cases = [SimpleNamespace(port="Nowshahr", law="damper", summary={"pto_gains": {"damping": c}})
             for c in (12000.0, 1.2e7)]
    nowshahr = next(line for line in quoted_rates_account(cases) if line.startswith("- Nowshahr"))
    assert "c = 1.2e+07 N m s/rad: P = c rate^2 = 7.5 kW, 0.0022 of the 3358.76 kW" in nowshahr
    assert "c = 1.2e+04 N m s/rad: P = c rate^2 = 0.0075 kW" in nowshahr
    assert "w theta = 0.97 rad/s, 39 times the rate it quotes" in nowshahr


def test_both_configurations_load():
    full, ci = load_study_config(FULL_CONFIG), load_study_config(CI_CONFIG)
    assert (full.runs.duration, full.runs.ramp_time, full.runs.dt) == (400.0, 100.0, 0.1)
    assert [(c.law, c.damping) for c in full.pto_cases] == [("damper", 12000.0), ("damper", 1.2e7),
                                                                ("optimal_passive", 0.0)]
    assert full.width_sweep.widths == [18, 19, 20, 21, 22, 23]
    assert ci.hindcast.is_file() and ci.runs.twin_config.is_file()


@pytest.mark.parametrize("change, expected", [
    ("runs: {duration: 50, ramp_time: 100}", "ramp_time (100.0 s) must be shorter than duration"),
    ("pto_cases: [{name: a, law: damper}]", "a damper needs damping > 0"),
    ("colour: blue", "colour: unknown key"),
    ("runs: {dt: -1}", "runs.dt: Input should be greater than 0"),
])
def test_bad_configuration_names_the_file_and_key(tmp_path, change, expected):
    key = change.split(":", 1)[0]  # the configuration without that key (and its indented lines), then the change
    text = re.sub(rf"(?m)^{key}:.*(\n  .*)*\n", "", CI_CONFIG.read_text()) + change + "\n"
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(expected)) as err:
        load_study_config(path)
    assert str(path) in str(err.value)


def test_cli_reports_bad_configuration_unknown_port_and_missing_hindcast(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\npto_cases: []\n")
    result = CliRunner().invoke(_app(), ["study", "--config", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "pto_cases" in result.output
    port = tmp_path / "port.yaml"
    port.write_text(CI_CONFIG.read_text().replace("ports: [Nowshahr, Anzali, Amirabad]", "ports: [Atlantis]"))
    result = CliRunner().invoke(_app(), ["study", "--config", str(port), "--out", str(tmp_path / "o"),
                                         "--no-progress"])
    assert result.exit_code == 1 and "Atlantis" in result.output
    result = CliRunner().invoke(_app(), ["study", "--config", str(CI_CONFIG), "--hindcast", str(tmp_path / "no.nc")])
    assert result.exit_code == 2 and "no.nc: no such file" in result.output
