"""The three-port study as one pipeline: site -> sea states -> designs -> BEM -> twin runs -> width sweep.

Every step reuses the project's modules: :func:`oswec_ros.site.assess_file`,
:func:`oswec_ros.design.design_for_site`, :func:`oswec_ros.hydro.get_hydro`,
the ROS 2 twin through :func:`oswec_ros.nodes.launch.run_processes` (each run
recorded to a bag by the ``recorder`` node when it is installed) and
:func:`oswec_ros.chain.simulate` for the headless width sweep. What comes out
(:class:`StudyResult`) names the file behind every number: the assessment's
summary.json, each design's device YAML and hydro database (HDF5), each twin
run's bag (or, without a recorder, the flap_dynamics node's NetCDF and
summary JSON).

Nothing here imports rclpy: the nodes run in their own processes. Progress goes to a
callback (:mod:`oswec_ros.progress`), what the study says to another (:data:`Notify`);
``oswec study`` draws and prints them.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import pandas as pd

from ..config import ConfigError, HydroSettings, load_sites
from ..progress import Progress, report
from ..spec import RunSpec
from ..waves import wave_field
from .config import PtoCase, StudyConfig


class StudyError(RuntimeError):
    """A step of the study failed (the message names the step, the port and the file)."""


#: how the study says what it does: ``notify(kind, text)``, ``kind`` one of "step" (a step
#: begins; ``text`` its title), "info", "note" or "warning"
Notify = Callable[[str, str], None]


def print_notes(kind: str, text: str) -> None:
    """The default :data:`Notify`: one plain line on stderr (a note or warning says so)."""
    print(f"{kind}: {text}" if kind in ("note", "warning") else text, file=sys.stderr, flush=True)


# --------------------------------------------------------------- results
@dataclass
class TwinCase:
    """One twin run of the study: a port, a PTO case, the files it produced."""

    port: str
    case: str                 # PtoCase.name
    law: str                  # 'damper' | 'optimal_passive'
    run_name: str
    work_dir: Path            # params.yaml and node logs
    netcdf: Path              # flap_dynamics' time series
    summary_json: Path        # flap_dynamics' live summary
    bag: Path | None          # bag folder (None: no recorder installed)
    live_summary: dict = field(default_factory=dict)  # TwinSummary.as_dict()
    bag_problem: str | None = None                    # why the bag cannot be used (then: the NetCDF)
    rejected_bags: list = field(default_factory=list)  # (bag, problem) of earlier attempts

    @property
    def uses_bag(self) -> bool:
        return self.bag is not None and self.bag_problem is None

    @property
    def source(self) -> Path:
        """The file the study's numbers for this run are read from: its bag, unless it has none or
        an incomplete one."""
        return self.bag if self.uses_bag else self.netcdf


@dataclass
class StudyResult:
    """Everything the report needs; every table row keeps the path of its source file."""

    config: StudyConfig
    out_dir: Path
    hydro_cache: Path
    assessment_json: Path
    synthetic: bool
    site_summary: pd.DataFrame            # the assessment's per-port summary
    seas: dict                            # port -> design.SeaState (the chosen point)
    designs: dict                         # port -> design.Design (device with the study's BEM settings)
    device_files: dict                    # port -> device YAML written by the study
    hydro: dict                           # port -> HingeHydro of the design
    runs: list[TwinCase]
    width_sweep: pd.DataFrame             # one row per port, width and PTO case
    timings: dict = field(default_factory=dict)  # step -> wall time [s]


# ------------------------------------------------------------- the steps
def assess_sites(cfg: StudyConfig, out_dir: Path, progress: Progress | None):
    """Site assessment of the configured hindcast into ``out_dir/site`` -> (Assessment, summary.json)."""
    from ..site import AssessmentError, HindcastError, assess_file
    from ..site.synthetic import synthetic_title

    try:
        sites = load_sites(cfg.sites)
        for port in cfg.ports:
            sites.site(port)
        result = assess_file(cfg.hindcast, sites=sites, spectrum=cfg.assessment.spectrum,
                             gamma=cfg.assessment.gamma, outlier_sigma=cfg.assessment.outlier_sigma,
                             progress=progress)
    except (HindcastError, AssessmentError, ConfigError) as e:
        raise StudyError(f"site assessment of {cfg.hindcast}: {e}") from None
    result.meta["synthetic"] = bool(synthetic_title(cfg.hindcast))
    paths = result.write(out_dir / "site")
    return result, paths[-1]


def chosen_sea_states(cfg: StudyConfig, assessment_json: Path) -> dict:
    """Each port's chosen point and its representative sea state (record-mean Hm0 and Tp)."""
    from ..design import DesignError, read_sea_state

    try:
        return {port: read_sea_state(assessment_json, port) for port in cfg.ports}
    except DesignError as e:
        raise StudyError(f"chosen points: {e}") from None


def _cached_hydro(cache: Path, progress: Progress | None):
    from ..hydro import get_hydro

    def hydro_fn(device):
        return get_hydro(device, cache_dir=cache, progress=progress)
    return hydro_fn


def with_bem(device, bem, name: str | None = None):
    """``device`` with the BEM settings ``bem`` (a :class:`BemSettings`), optionally renamed."""
    hydro = HydroSettings.model_validate({**device.hydro.model_dump(), **bem.model_dump()})
    return device.model_copy(update={"hydro": hydro, **({"name": name} if name else {})})


def design_ports(cfg: StudyConfig, seas: dict, out_dir: Path, cache: Path, progress: Progress | None):
    """Flap design per port -> (designs, device files); the devices get the study's BEM settings."""
    from ..design import DesignError, design_for_site, write_design

    sites = load_sites(cfg.sites)
    designs, files = {}, {}
    for port, sea in seas.items():
        d = cfg.design
        try:
            design = design_for_site(port, sea, widths=d.widths, criterion=d.criterion,
                                     target_period=d.target_period, panel_size=d.panel_size,
                                     n_omega=d.n_omega, rho=sites.rho, g=sites.g,
                                     hydro_fn=_cached_hydro(cache, progress), progress=progress)
        except DesignError as e:
            raise StudyError(f"flap design for {port}: {e}") from None
        design = replace(design, device=with_bem(design.device, cfg.bem))
        designs[port] = design
        files[port] = write_design(design, out_dir / "devices" / f"{port.lower()}.yaml")
    return designs, files


def recorder_installed() -> bool:
    """Whether the twin has its ``recorder`` node (issue 7) on this installation."""
    return importlib.util.find_spec("oswec_ros.nodes.recorder") is not None


#: the recorder's parameter holding the bag folder it writes
RECORDER_BAG_PARAM = "bag"


def run_spec(cfg: StudyConfig, device_file: Path, sea, case: PtoCase) -> RunSpec:
    """One study run as a :class:`RunSpec`: the port's design in its representative sea under the case's law."""
    pto = {"kind": case.law, **({"damping": case.damping} if case.law == "damper" else {})}
    return RunSpec(device=device_file, wave=cfg.sea_state.wave_spec(sea.hm0, sea.tp, cfg.runs.ramp_time), pto=pto,
                   settings={"duration": cfg.runs.duration, "dt": cfg.runs.dt})


def twin_overrides(cfg: StudyConfig, device_file: Path, sea, case: PtoCase, cache: Path,
                   files: dict[str, Path]) -> list[str]:
    """The ``node.param=value`` overrides of one study run on top of the twin's params file."""
    items = run_spec(cfg, device_file, sea, case).twin_overrides() + [
        f"/**.hydro_cache={cache}", f"flap_dynamics.mode={cfg.runs.mode}",
        f"flap_dynamics.output_path={files['netcdf']}", f"flap_dynamics.summary_path={files['summary']}"]
    if files.get("bag") is not None:
        items.append(f"recorder.{RECORDER_BAG_PARAM}={files['bag']}")
    return items


def run_twin_case(cfg: StudyConfig, port: str, case: PtoCase, device_file: Path, sea, *, run_dir: Path,
                  bag: Path | None, cache: Path, env: dict) -> TwinCase:
    """One twin run through the ROS 2 nodes (separate processes); raises StudyError if incomplete."""
    from ..nodes import launch

    run_dir.mkdir(parents=True, exist_ok=False)
    files = {"netcdf": run_dir / "timeseries.nc", "summary": run_dir / "summary.json", "bag": bag}
    twin_cfg = launch.TwinConfig(cfg.runs.twin_config, twin_overrides(cfg, device_file, sea, case, cache, files))
    extra = ("recorder",) if bag is not None else ()
    try:
        result = launch.run_processes(twin_cfg, work_dir=run_dir, env=env, extra_nodes=extra)
    except launch.TwinError as e:
        raise StudyError(f"twin run {port}/{case.name}: {e}") from None
    if result.summary is None or not result.summary["complete"]:
        logs = "\n".join(f"--- {n}:\n{result.log_tail(n)}" for n in result.log_files)
        raise StudyError(f"twin run {port}/{case.name} did not complete (exit codes {result.exit_codes}); "
                         f"logs in {run_dir}\n{logs}")
    return TwinCase(port=port, case=case.name, law=case.law, run_name=run_dir.name, work_dir=run_dir,
                    netcdf=files["netcdf"], summary_json=files["summary"], bag=bag,
                    live_summary=result.summary)


def bag_problem(bag: Path, n_steps: int) -> str | None:
    """What makes ``bag`` unfit for the study's numbers, or None: it must be finished and hold the
    wave spectrum and every flap state flap_dynamics published (steps 0 .. n_steps)."""
    from ..record import Bag, BagError

    try:
        b = Bag(bag)
        counts = b.message_counts()
    except BagError as e:
        return str(e)
    if not b.finished:
        return "the MCAP file is not finished"
    if counts.get("/wave_spectrum", 0) != 1 or counts.get("/flap_state", 0) != n_steps + 1:
        return (f"it holds {counts.get('/flap_state', 0)} of the {n_steps + 1} flap states and "
                f"{counts.get('/wave_spectrum', 0)} wave spectra published (the recorder missed messages)")
    return None


def run_twin_cases(cfg: StudyConfig, seas: dict, device_files: dict, out_dir: Path, cache: Path, *,
                   stamp: str, env: dict, progress: Progress | None, notify: Notify) -> list[TwinCase]:
    """Every port x PTO case through the twin; bags in ``cfg.bags_dir/<study>-<stamp>-<port>-<case>``."""
    record = recorder_installed()
    if not record:
        notify("note", "the twin's recorder node is not installed: no bags; the study "
                       "reads the flap_dynamics node's NetCDF and summary instead")
    runs = []
    total = len(seas) * len(cfg.pto_cases)
    for port, sea in seas.items():
        for case in cfg.pto_cases:
            report(progress, len(runs), total, f"twin run {port} / {case.name}")
            runs.append(_recorded_run(cfg, port, case, device_files[port], sea, out_dir, cache, env,
                                      f"{cfg.name}-{stamp}-{port.lower()}-{case.name}", record, notify))
    report(progress, len(runs), total, "twin runs (ROS 2 nodes)")
    return runs


def _recorded_run(cfg, port, case, device_file, sea, out_dir, cache, env, name, record, notify) -> TwinCase:
    """A twin run, repeated (``runs.record_retries`` times) while it had faults or its bag misses
    messages. A run with faults in every attempt is an error; a bag still incomplete after the
    retries is replaced by the run's NetCDF, and the report says why."""
    n_steps = int(round(cfg.runs.duration / cfg.runs.dt))
    rejected = []
    for attempt in range(cfg.runs.record_retries + 1):
        run_name = name if attempt == 0 else f"{name}-retry{attempt}"
        run = run_twin_case(cfg, port, case, device_file, sea, run_dir=out_dir / "runs" / run_name,
                            bag=cfg.bags_dir / run_name if record else None, cache=cache, env=env)
        faults = {k: v for k, v in run.live_summary["faults"].items() if v}
        if faults:  # e.g. commands from another twin on the same ROS_DOMAIN_ID: never keep such a run
            problem = f"the run had faults {faults} (another twin on ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}?)"
        else:
            problem = run.bag_problem = bag_problem(run.bag, n_steps) if record else None
        run.rejected_bags = list(rejected)
        if problem is None:
            return run
        notify("warning", f"run {run_name}: {problem}")
        rejected.append((run.bag or run.work_dir, problem))
    if faults:
        raise StudyError(f"twin run {port}/{case.name}: faults in every attempt ({rejected[-1][1]}); "
                         f"logs in {run.work_dir}")
    return run


def _pto_model(case: PtoCase, hydro, dt: float, wave):
    """The case's law from the controller registry, reset on the flap in ``wave``."""
    from ..control import Limits, controller_pto

    return controller_pto(case.law, {"damping": case.damping} if case.law == "damper" else {}, hydro, dt, wave,
                          Limits())


def sea_wave(cfg: StudyConfig, sea, water_depth: float):
    """The representative sea as the sea_state node builds it (same parameters, same phases)."""
    return wave_field(cfg.sea_state.wave_spec(sea.hm0, sea.tp, cfg.runs.ramp_time), water_depth=water_depth)


def width_sweep(cfg: StudyConfig, seas: dict, designs: dict, cache: Path, *,
                progress: Progress | None = None) -> pd.DataFrame:
    """Capture factor against flap width at each port: headless chain runs (no ROS), same sea and PTO cases."""
    from ..chain import simulate
    from ..design import flap_device
    from ..hydro import get_hydro

    sites = load_sites(cfg.sites)
    rows = []
    widths = sorted(cfg.width_sweep.widths)
    total, done = len(seas) * len(widths), 0
    for port, sea in seas.items():
        depth = designs[port].device.water_depth
        wave = sea_wave(cfg, sea, depth)
        for w in widths:
            report(progress, done, total, f"width sweep {port} {w:g} m")
            dev = with_bem(flap_device(f"{port.lower()}_w{w:g}", depth, w, rho=sites.rho, g=sites.g),
                           cfg.width_sweep.bem)
            hydro = get_hydro(dev, cache_dir=cache)
            for case in cfg.pto_cases:
                model = _pto_model(case, hydro, cfg.runs.dt, wave)
                res = simulate(hydro, wave, model, duration=cfg.runs.duration, dt=cfg.runs.dt)
                p = res.summary.power
                rows.append({"port": port, "width": w, "case": case.name,
                             "damping": res.summary.pto_gains["damping"],
                             "natural_period": hydro.natural_period, "mean_power": p.mean_power,
                             "incident_power": p.incident_power, "energy_flux": p.energy_flux,
                             "capture_factor": p.capture_factor, "hydro_file": hydro.meta["path"]})
            done += 1
    report(progress, done, total, "width sweep (headless)")
    return pd.DataFrame(rows)


# ------------------------------------------------------------ the whole
def run_study(cfg: StudyConfig, out_dir, *, hydro_cache=None, hindcast=None, domain_id: int | None = None,
              progress: Progress | None = None, notify: Notify = print_notes) -> StudyResult:
    """Run the whole study into ``out_dir`` and return its :class:`StudyResult` (no report yet).

    ``hindcast`` overrides the configuration's file; ``hydro_cache`` the hydro cache folder
    (default: :func:`oswec_ros.hydro.default_cache_dir`); ``domain_id`` the nodes' ROS_DOMAIN_ID;
    ``progress`` (:mod:`oswec_ros.progress`) follows each step in turn, ``notify`` (:data:`Notify`)
    is told each step, its findings and warnings.
    """
    from ..hydro import default_cache_dir, get_hydro
    from ..nodes import launch

    if hindcast is not None:
        cfg = cfg.model_copy(update={"hindcast": Path(hindcast).resolve()})
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    cache = Path(hydro_cache).resolve() if hydro_cache else default_cache_dir()
    stamp = time.strftime("%Y%m%dT%H%M%S")
    timings = {}

    def step(title: str):
        notify("step", title)
        timings[title] = time.perf_counter()

    def done(title: str):
        timings[title] = time.perf_counter() - timings[title]

    step("1/5 site assessment")
    assessment, assessment_json = assess_sites(cfg, out_dir, progress)
    seas = chosen_sea_states(cfg, assessment_json)
    for port, s in seas.items():
        notify("info", f"{port}: point {s.point_id}, depth {s.depth:.1f} m, sea state Hm0 {s.hm0:.2f} m, "
                       f"Tp {s.tp:.2f} s (record means)")
    done("1/5 site assessment")
    step("2/5 flap design per port")
    designs, device_files = design_ports(cfg, seas, out_dir, cache, progress)
    for port, d in designs.items():
        notify("info", f"{port}: {d.device.flap.width:g} x {d.device.flap_height:g} m ({device_files[port]})")
    done("2/5 flap design per port")
    step("3/5 BEM per design")
    hydro = {port: get_hydro(d.device, cache_dir=cache, progress=progress) for port, d in designs.items()}
    done("3/5 BEM per design")
    step("4/5 twin runs through the ROS 2 nodes")
    env = launch.ros_environment(domain_id, log_dir=str(out_dir / "ros_logs"))
    runs = run_twin_cases(cfg, seas, device_files, out_dir, cache, stamp=stamp, env=env, progress=progress,
                          notify=notify)
    done("4/5 twin runs through the ROS 2 nodes")
    step("5/5 width sweep (headless chain)")
    sweep = width_sweep(cfg, seas, designs, cache, progress=progress)
    done("5/5 width sweep (headless chain)")
    return StudyResult(config=cfg, out_dir=out_dir, hydro_cache=cache, assessment_json=assessment_json,
                       synthetic=bool(assessment.meta["synthetic"]), site_summary=assessment.summary,
                       seas=seas, designs=designs, device_files=device_files, hydro=hydro, runs=runs,
                       width_sweep=sweep, timings=timings)
