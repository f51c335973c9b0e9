"""``oswec twin``: run the ROS 2 digital twin, record it, show it in Rerun, print its summary.

    oswec twin [--config FILE] [--device FILE | --array FILE] [--set NODE.PARAM=VALUE ...] [--mode lockstep|realtime]
               [--duration S] [--name RUN] [--bags DIR] [--no-record] [--allow-faults]
               [--rerun spawn|web|save|connect|URL] [--rerun-url URL] [--in-process]
               [--controller SPEC [--controller-param K=V ...] | --no-controller]

By default the recorder node writes the run to ``<bags>/<name>/`` (rosbag2
layout, MCAP) with the run's summary beside it (``summary.json``); ``--rerun``
adds the rerun_bridge node (``save``: ``<bags>/<name>/<name>.rrd``).
``--device FILE`` (the nodes' shared ``device`` parameter) runs FILE's hydro and its
``pto`` block. The sea, PTO, limit and duration options are ``oswec simulate``'s (the fields of one
:class:`oswec_ros.spec.RunSpec`, :mod:`.run_options`): the same options run the same sea and give
the same numbers on both paths; ``--set NODE.PARAM=VALUE`` sets any node parameter. ``--array FILE``
runs an array of flaps (config/devices/arrays/): one pto_controller per flap in the flap's
namespace, topics /flap_N/flap_state, /flap_N/pto_command, /flap_N/power (docs/array.md).
``--controller SPEC`` runs a :class:`oswec_ros.control.Controller` in pto_controller instead;
``--no-controller`` starts none, and the plant waits for an external node speaking the lockstep
protocol (docs/control.md).

The bag folder is reserved (created) before anything else, so two runs never share one; a
failed start removes it again. Exit status (docs/twin.md, "Faults"): 0 a complete run without
faults, 1 an incomplete or failed run (Ctrl-C, SIGTERM, SIGHUP, a full disk), 2 bad input or a
refused start, 3 a complete run with faults (fallbacks, late/stale/rejected commands, a node
that died, lost messages, messages of another run) unless ``--allow-faults``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
import time
from enum import Enum
from pathlib import Path

from typing import Optional

import typer
from rich.markup import escape

from ..config import CONFIG_DIR, DiscretisationKind, PtoKind, SpectrumKind
from .twin_report import node_faults, report, report_bag
from .run_options import LIMIT_OPTIONS, PTO_OPTIONS, SETTINGS_OPTIONS, WAVE_OPTIONS, WaveKind, run_spec

DEFAULT_CONFIG = CONFIG_DIR / "twin" / "default.yaml"
EXIT_INCOMPLETE, EXIT_REFUSED, EXIT_FAULTS = 1, 2, 3


class Mode(str, Enum):
    lockstep = "lockstep"
    realtime = "realtime"


def twin(
    config: Path = typer.Option(DEFAULT_CONFIG, "--config", "-c", help="ROS params file of the twin's nodes."),
    device: Path = typer.Option(None, "--device", "-d", help="Device YAML: its hydro and its PTO "
                                "(default: the config's device)."),
    array: Path = typer.Option(None, "--array", help="Array file (config/devices/arrays/): N coupled flaps, "
                               "one controller per flap, topics under /flap_N (docs/array.md)."),
    mode: Mode = typer.Option(None, help="Stepping mode (default: the config's, lockstep)."),
    duration: Optional[float] = SETTINGS_OPTIONS["duration"],
    dt: Optional[float] = SETTINGS_OPTIONS["dt"],
    wave: Optional[WaveKind] = WAVE_OPTIONS["kind"],
    height: Optional[float] = WAVE_OPTIONS["height"],
    period: Optional[float] = WAVE_OPTIONS["period"],
    hs: Optional[float] = WAVE_OPTIONS["hs"],
    tp: Optional[float] = WAVE_OPTIONS["tp"],
    spectrum: Optional[SpectrumKind] = WAVE_OPTIONS["spectrum"],
    gamma: Optional[float] = WAVE_OPTIONS["gamma"],
    seed: Optional[int] = WAVE_OPTIONS["seed"],
    n_components: Optional[int] = WAVE_OPTIONS["n_components"],
    discretisation: Optional[DiscretisationKind] = WAVE_OPTIONS["discretisation"],
    ramp: Optional[float] = WAVE_OPTIONS["ramp_time"],
    direction: Optional[float] = WAVE_OPTIONS["direction"],
    pto: Optional[PtoKind] = PTO_OPTIONS["kind"],
    damping: Optional[float] = PTO_OPTIONS["damping"],
    stiffness: Optional[float] = PTO_OPTIONS["stiffness"],
    torque_limit: Optional[float] = LIMIT_OPTIONS["torque_limit"],
    stroke_limit: Optional[float] = LIMIT_OPTIONS["stroke_limit"],
    json_out: Path = typer.Option(None, "--json", help="Write the run summary here (JSON)."),
    output: Path = typer.Option(None, "--out", help="Write the flap time series here (NetCDF)."),
    set_: list[str] = typer.Option([], "--set", help="Override a parameter: NODE.PARAM=VALUE (repeatable)."),
    in_process: bool = typer.Option(False, "--in-process", help="All nodes in this process (one executor)."),
    record: bool = typer.Option(True, "--record/--no-record", help="Record the run (bag in --bags/--name)."),
    name: str = typer.Option(None, "--name", help="Run name: the bag folder, a plain name "
                             "(default run-<UTC date-time>-<pid>)."),
    bags: Path = typer.Option(Path("bags"), "--bags", help="Folder of the recorded runs."),
    rerun: str = typer.Option(None, "--rerun", help="Show the run in Rerun: spawn | web | save | connect "
                              "| a gRPC URL (rerun+http://HOST:PORT/proxy)."),
    rerun_url: str = typer.Option("", "--rerun-url", help="Viewer URL for --rerun connect."),
    domain_id: int = typer.Option(None, help="ROS_DOMAIN_ID for the nodes (default: env or per process)."),
    keep: bool = typer.Option(False, help="Keep the work folder (params file, node logs)."),
    allow_faults: bool = typer.Option(False, "--allow-faults", help="Exit 0, not 3, for a complete run "
                                      "with faults (fallbacks, lost messages, a node that died)."),
    standard_topics: bool = typer.Option(True, "--standard-topics/--no-standard-topics",
                                         help="Publish (and record) /joint_states, /markers, /diagnostics "
                                         "for RViz, Foxglove and PlotJuggler."),
    foxglove: int = typer.Option(None, "--foxglove", help="Serve the run live to Foxglove on "
                                 "ws://127.0.0.1:PORT (e.g. 8765)."),
    controller: str = typer.Option(None, "--controller", help="Run this Controller in pto_controller: a "
                                   "built-in name, path/to/file.py:Class or module:Class (docs/control.md)."),
    controller_param: list[str] = typer.Option([], "--controller-param", help="A controller parameter "
                                               "KEY=VALUE (repeatable)."),
    no_controller: bool = typer.Option(False, "--no-controller", help="Start no pto_controller: the plant "
                                       "waits for your node on /pto_command (docs/control.md)."),
) -> None:
    """Run the digital twin: sea_state, pto_controller and flap_dynamics nodes over ROS 2, recorded."""
    from rich.console import Console

    from .. import viz

    console = Console(stderr=True)
    try:
        name = _run_name(name)
        spec = run_spec(wave=dict(kind=wave, height=height, period=period, hs=hs, tp=tp, spectrum=spectrum,
                                  gamma=gamma, seed=seed, n_components=n_components, discretisation=discretisation,
                                  ramp_time=ramp, direction=direction),
                        pto=dict(kind=pto, damping=damping, stiffness=stiffness),
                        limits=dict(torque_limit=torque_limit, stroke_limit=stroke_limit),
                        settings=dict(duration=duration, dt=dt))
        target = viz.RerunTarget.parse(rerun, rerun_url) if rerun else None
        controller_args = controller_overrides(controller, controller_param, no_controller)
        plant_overrides = _plant_overrides(device, array)
    except ValueError as e:
        _error(console, e)
        raise typer.Exit(EXIT_REFUSED)
    bag_dir = (bags / name).resolve()
    if record:
        reserve_bag_folder(console, bag_dir)
    run = TwinCommand(console, config, name, bag_dir if record else None, target, in_process, keep)
    run.with_controller = not no_controller
    # the options' run spec first, so that an explicit --set wins
    overrides = plant_overrides + spec.twin_overrides(only_given=True) + _overrides(set_, mode, output) + controller_args
    if standard_topics or foxglove:
        run.extra_followers = ("standard_topics",)
        overrides += [f"standard_topics.foxglove_port={foxglove}"] if foxglove else []
    with _signals_as_interrupt() as stopped:
        code = run.execute(overrides, domain_id, json_out, allow_faults, stopped)
    raise typer.Exit(code)


def _error(console, message) -> None:
    """The one-line error (its text is no Rich markup: ``[m]`` stays)."""
    console.print(f"[red]error:[/] {escape(str(message))}")


def _run_name(name: str | None) -> str:
    """``--name`` as a plain folder name; default run-<UTC date-time>-<pid> (two launchers started
    in the same second get different ones)."""
    if name is None:
        return time.strftime("run-%Y%m%d-%H%M%S", time.gmtime()) + f"-{os.getpid()}"
    if not name or name in (".", "..") or "/" in name or os.sep in name or "\0" in name:
        raise ValueError(f"--name {name!r}: a plain name (no '/', not '.' or '..'): the bag folder inside --bags")
    return name


def reserve_bag_folder(console, bag_dir: Path) -> None:
    """Create the bag folder, atomically: a name another run has taken is refused (exit 2)."""
    try:
        bag_dir.parent.mkdir(parents=True, exist_ok=True)
        bag_dir.mkdir()
    except FileExistsError:
        _error(console, f"bag folder {bag_dir} exists already (another run's): choose another --name")
        raise typer.Exit(EXIT_REFUSED)
    except OSError as e:
        _error(console, f"--bags: cannot create {bag_dir}: {e.strerror}")
        raise typer.Exit(EXIT_REFUSED)


class Stopped:
    """Whether SIGTERM or SIGHUP came (then the viewer is not served on after the run)."""
    signum = None


@contextlib.contextmanager
def _signals_as_interrupt():
    """SIGTERM and SIGHUP stop the run as Ctrl-C does (KeyboardInterrupt): nodes stopped cleanly,
    the summary of the part that ran printed, the viewer stopped."""
    stopped = Stopped()

    def interrupt(signum, frame):
        stopped.signum = signum
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield stopped
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class TwinCommand:
    """One ``oswec twin`` run: prepare, run, report, clean up (work folder, viewer, a failed
    start's bag folder)."""

    def __init__(self, console, config: Path, name: str, bag_dir: Path | None, target, in_process: bool,
                 keep: bool):
        self.console, self.config, self.name, self.bag_dir = console, config, name, bag_dir
        self.target, self.in_process, self.keep = target, in_process, keep
        self.work_dir = Path(tempfile.mkdtemp(prefix="oswec-twin-"))
        self.viewer, self.started = None, False
        self.extra_followers: tuple[str, ...] = ()  # e.g. standard_topics
        self.with_controller = True  # False: --no-controller

    def execute(self, overrides: list[str], domain_id, json_out, allow_faults: bool, stopped) -> int:
        from ..nodes import launch
        try:
            result = self._run(overrides, domain_id)
            code = self._report(result, json_out, allow_faults)
            self._serve_viewer(stopped)
            return code
        except launch.TwinError as e:
            _error(self.console, e)
            self._free_bag_folder()
            return EXIT_REFUSED
        except KeyboardInterrupt:
            if not self.started:  # nothing ran
                self.console.print("[yellow]stopped before the run started[/]")
                self._free_bag_folder()
            return EXIT_INCOMPLETE
        finally:
            self._clean_up(stopped)

    def _serve_viewer(self, stopped) -> None:
        """After a run, serve the web viewer until Ctrl-C, SIGTERM or SIGHUP: the run's exit status
        stands (the signal only ends the serving)."""
        if self.viewer is None or not self.viewer.web_url or stopped.signum is not None:
            return
        self.viewer.serve(lambda text: self.console.print(text, soft_wrap=True))

    def _run(self, overrides: list[str], domain_id):
        from ..nodes import launch
        from ..record import TWIN_TOPICS
        from ..rosenv import discovery_range
        from .progress import progress_bar

        extra = list(self.extra_followers)
        if self.bag_dir is not None:
            extra.append("recorder")
            overrides += [f"recorder.bag={self.bag_dir}", f"recorder.run_name={self.name}"]
            if "standard_topics" in extra:  # record them like the rest
                overrides.append(f"recorder.topics=[{', '.join(TWIN_TOPICS)}]")
        cfg = launch.TwinConfig(self.config, overrides, controller=self.with_controller)
        env = launch.ros_environment(domain_id)
        params = launch.checked_node_params(cfg, tuple(extra) + (("rerun_bridge",) if self.target else ()))
        if self.in_process:
            launch.refuse_array_in_process(cfg)
        self.console.print(f"[bold]hydro database[/] for {params.get('array') or params.get('device')}")
        with progress_bar() as progress:
            launch.prepare_hydro(params, progress)
        if self.target is not None:
            cfg.overrides += self._start_viewer()
            extra.append("rerun_bridge")
        self.console.print(f"starting the twin ({'one process' if self.in_process else 'one process per node'}, "
                           f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, discovery {discovery_range(env)})"
                           + (f", recording to {self.bag_dir}" if self.bag_dir else ""))
        self.console.print(f"watch it: export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} "
                           f"ROS_AUTOMATIC_DISCOVERY_RANGE={discovery_range(env)}")
        if not self.with_controller:
            topics = "/pto_command and subscribes to /flap_state" if not params.get("array") else \
                "/flap_N/pto_command and subscribes to /flap_N/flap_state, for every flap N (one node may serve all)"
            self.console.print(f"no pto_controller (--no-controller): start your controller with that environment; "
                               f"the plant waits {params.get('startup_timeout', 60.0):g} s for one node that "
                               f"publishes {topics} (docs/control.md)")
        self.started = True
        if self.in_process:
            return launch.run_in_process(cfg, work_dir=self.work_dir, extra_nodes=tuple(extra), env=env)
        return launch.run_processes(cfg, work_dir=self.work_dir, env=env, extra_nodes=tuple(extra))

    def _start_viewer(self) -> list[str]:
        """Start the viewer the target needs; the bridge's overrides."""
        from ..nodes.launch import TwinError
        try:
            self.viewer, url = self.target.start(log_file=self.work_dir / "rerun.log")
        except (RuntimeError, FileNotFoundError) as e:
            raise TwinError(f"Rerun viewer: {e}") from None
        if self.viewer is not None and self.viewer.web_url:
            self.console.print(f"Rerun web viewer: {self.viewer.web_url}")
        self.rrd = (self.bag_dir or Path.cwd()) / f"{self.name}.rrd"
        return _bridge_overrides(self.target, url, self.rrd, self.name)

    def _report(self, result, json_out, allow_faults: bool) -> int:
        """Print the summary and the bag; the exit status."""
        report(self.console, result, json_out)
        faults = node_faults(self.console, result)
        disk_full = False
        if self.bag_dir is not None:
            bag_faults, disk_full = report_bag(self.console, self.bag_dir, result, self.work_dir)
            faults += bag_faults
        if self.target is not None and self.target.kind == "save":
            self.console.print(f"Rerun recording: {self.rrd}")
        if result.summary is None or not result.summary["complete"] or disk_full:
            return EXIT_INCOMPLETE
        if faults:
            self.console.print(f"[yellow]the run completed with faults:[/] {'; '.join(faults)}"
                               + (" (allowed)" if allow_faults else f" (exit status {EXIT_FAULTS}; "
                                  "--allow-faults to accept them)"))
            return 0 if allow_faults else EXIT_FAULTS
        return 0

    def _free_bag_folder(self) -> None:
        """A start that failed leaves no folder behind (it would block the name)."""
        if self.bag_dir is not None:
            shutil.rmtree(self.bag_dir, ignore_errors=True)

    def _clean_up(self, stopped) -> None:
        # the web viewer is stopped after serving; a native one stays open unless we were terminated
        if self.viewer is not None and (self.viewer.web_url or stopped.signum is not None):
            self.viewer.stop()
        if self.keep:
            self.console.print(f"work folder kept: {self.work_dir}")
        else:
            shutil.rmtree(self.work_dir, ignore_errors=True)


def _plant_overrides(device: Path | None, array: Path | None) -> list[str]:
    """The shared ``device`` (and ``array``) parameters of ``--device`` / ``--array``: an array's
    nodes take its design's device file."""
    if array is None:
        return [] if device is None else [f"/**.device={device.resolve()}"]
    if device is not None:
        raise ValueError("--array FILE names its flaps' device file itself: leave out --device")
    from ..array.layout import load_array
    from ..config import ConfigError
    try:
        loaded = load_array(array)
    except ConfigError as e:
        raise ValueError(f"--array: {e}") from None
    return [f"/**.array={Path(loaded.source).resolve()}", f"/**.device={Path(loaded.device_source).resolve()}"]


def _overrides(set_, mode, output) -> list[str]:
    overrides = list(set_)
    if mode is not None:
        overrides.append(f"flap_dynamics.mode={mode.value}")
    if output is not None:
        overrides.append(f"flap_dynamics.output_path={output.resolve()}")
    return overrides


def controller_overrides(controller: str | None, params: list[str], no_controller: bool) -> list[str]:
    """pto_controller's ``controller`` and ``controller_params`` from the options."""
    if no_controller and (controller or params):
        raise ValueError("--no-controller starts no pto_controller: --controller and --controller-param "
                         "would have nothing to run in")
    if params and not controller:
        raise ValueError("--controller-param needs --controller")
    if not controller:
        return []
    return [f"pto_controller.controller={json.dumps(controller)}"] + \
        ([f"pto_controller.controller_params={json.dumps(list(params))}"] if params else [])


def _bridge_overrides(target, url: str, rrd: Path, name: str) -> list[str]:
    if target.kind == "save":
        return ["rerun_bridge.sink=save", f"rerun_bridge.rrd_path={rrd}", f"rerun_bridge.recording_id={name}"]
    return ["rerun_bridge.sink=connect", f"rerun_bridge.url={url}", f"rerun_bridge.recording_id={name}"]


def register(app: typer.Typer) -> None:
    app.command("twin")(twin)
