"""``oswec twin``: run the ROS 2 digital twin, record it, show it in Rerun, print its summary.

    oswec twin [--config FILE] [--device FILE] [--set NODE.PARAM=VALUE ...] [--mode lockstep|realtime]
               [--duration S] [--name RUN] [--bags DIR] [--no-record]
               [--rerun spawn|web|save|connect|URL] [--rerun-url URL] [--in-process]

By default the recorder node writes the run to ``<bags>/<name>/`` (rosbag2
layout, MCAP) with the live summary beside it (``summary.json``); ``--rerun``
adds the rerun_bridge node (``save``: ``<bags>/<name>/<name>.rrd``).
``--device FILE`` (the nodes' shared ``device`` parameter) runs FILE's hydro and its
``pto`` block; ``--set pto_controller.pto.damping=...`` overrides a field of it.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from enum import Enum
from pathlib import Path

import typer

from ..config import CONFIG_DIR
from .progress import progress_bar

DEFAULT_CONFIG = CONFIG_DIR / "twin" / "default.yaml"


class Mode(str, Enum):
    lockstep = "lockstep"
    realtime = "realtime"


def twin(
    config: Path = typer.Option(DEFAULT_CONFIG, "--config", "-c", help="ROS params file of the twin's nodes."),
    device: Path = typer.Option(None, "--device", "-d", help="Device YAML: its hydro and its PTO "
                                "(default: the config's device)."),
    mode: Mode = typer.Option(None, help="Stepping mode (default: the config's, lockstep)."),
    duration: float = typer.Option(None, help="Simulated time [s] (default: the config's)."),
    json_out: Path = typer.Option(None, "--json", help="Write the run summary here (JSON)."),
    output: Path = typer.Option(None, "--out", help="Write the flap time series here (NetCDF)."),
    set_: list[str] = typer.Option([], "--set", help="Override a parameter: NODE.PARAM=VALUE (repeatable)."),
    in_process: bool = typer.Option(False, "--in-process", help="All nodes in this process (one executor)."),
    record: bool = typer.Option(True, "--record/--no-record", help="Record the run (bag in --bags/--name)."),
    name: str = typer.Option(None, "--name", help="Run name: the bag folder (default run-<UTC date-time>)."),
    bags: Path = typer.Option(Path("bags"), "--bags", help="Folder of the recorded runs."),
    rerun: str = typer.Option(None, "--rerun", help="Show the run in Rerun: spawn | web | save | connect "
                              "| a gRPC URL (rerun+http://HOST:PORT/proxy)."),
    rerun_url: str = typer.Option("", "--rerun-url", help="Viewer URL for --rerun connect."),
    domain_id: int = typer.Option(None, help="ROS_DOMAIN_ID for the nodes (default: env or per process)."),
    keep: bool = typer.Option(False, help="Keep the work folder (params file, node logs)."),
) -> None:
    """Run the digital twin: sea_state, pto_controller and flap_dynamics nodes over ROS 2, recorded."""
    from rich.console import Console

    from .. import viz
    from ..rosenv import discovery_range
    from ..nodes import launch

    console = Console(stderr=True)
    name = name or time.strftime("run-%Y%m%d-%H%M%S", time.gmtime())
    bag_dir = (bags / name).resolve()
    try:
        target = viz.RerunTarget.parse(rerun, rerun_url) if rerun else None
    except ValueError as e:
        console.print(f"[red]error:[/] {e}")
        raise typer.Exit(2)
    if record and bag_dir.exists():
        console.print(f"[red]error:[/] bag folder {bag_dir} exists already: choose another --name")
        raise typer.Exit(2)
    overrides = _overrides(set_, device, mode, duration, output)
    extra = []
    if record:
        extra.append("recorder")
        overrides += [f"recorder.bag={bag_dir}", f"recorder.run_name={name}",
                      f"flap_dynamics.summary_path={bag_dir / 'summary.json'}"]
    cfg = launch.TwinConfig(config, overrides)
    work_dir = Path(tempfile.mkdtemp(prefix="oswec-twin-"))
    viewer = None
    try:
        params = cfg.node_params(cfg.parameters(), "flap_dynamics")
        console.print(f"[bold]hydro database[/] for {params.get('device')}")
        with progress_bar() as progress:
            launch.prepare_hydro(params, progress)
        if target is not None:
            viewer, url = _start_viewer(target, work_dir)
            rrd = (bag_dir if record else Path.cwd()) / f"{name}.rrd"
            cfg.overrides += _bridge_overrides(target, url, rrd, name)
            extra.append("rerun_bridge")
            if viewer is not None and viewer.web_url:
                console.print(f"Rerun web viewer: {viewer.web_url}")
        env = launch.ros_environment(domain_id)
        console.print(f"starting the twin ({'one process' if in_process else 'one process per node'}, "
                      f"ROS_DOMAIN_ID {env['ROS_DOMAIN_ID']}, discovery {discovery_range(env)})"
                      + (f", recording to {bag_dir}" if record else ""))
        console.print(f"watch it: export ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} ROS_AUTOMATIC_DISCOVERY_RANGE={discovery_range(env)}")
        result = (launch.run_in_process(cfg, work_dir=work_dir, extra_nodes=tuple(extra)) if in_process
                  else launch.run_processes(cfg, work_dir=work_dir, env=env, extra_nodes=tuple(extra)))
    except launch.TwinError as e:
        console.print(f"[red]error:[/] {e}")
        raise typer.Exit(2)
    _report(console, result, json_out)
    if record:
        _report_bag(console, bag_dir, result)
    if target is not None and target.kind == "save":
        console.print(f"Rerun recording: {rrd}")
    if keep:
        console.print(f"work folder kept: {work_dir}")
    else:
        shutil.rmtree(work_dir, ignore_errors=True)
    if viewer is not None and viewer.web_url:
        console.print(f"serving the Rerun web viewer at {viewer.web_url} (Ctrl-C to stop)")
        viewer.wait()
    if result.summary is None or not result.summary["complete"]:
        raise typer.Exit(1)


def _start_viewer(target, work_dir: Path):
    from ..nodes.launch import TwinError
    try:
        return target.start(log_file=work_dir / "rerun.log")
    except (RuntimeError, FileNotFoundError) as e:
        raise TwinError(f"Rerun viewer: {e}") from None


def _overrides(set_, device, mode, duration, output) -> list[str]:
    overrides = list(set_)
    if device is not None:
        overrides.append(f"/**.device={device.resolve()}")
    if mode is not None:
        overrides.append(f"flap_dynamics.mode={mode.value}")
    if duration is not None:
        overrides.append(f"flap_dynamics.duration={duration}")
    if output is not None:
        overrides.append(f"flap_dynamics.output_path={output.resolve()}")
    return overrides


def _bridge_overrides(target, url: str, rrd: Path, name: str) -> list[str]:
    if target.kind == "save":
        return ["rerun_bridge.sink=save", f"rerun_bridge.rrd_path={rrd}", f"rerun_bridge.recording_id={name}"]
    return ["rerun_bridge.sink=connect", f"rerun_bridge.url={url}", f"rerun_bridge.recording_id={name}"]


def _report(console, result, json_out: Path | None) -> None:
    from ..run import summary_text

    if result.summary is None:
        console.print("[red]the run produced no summary[/]")
        for node, code in result.exit_codes.items():
            console.print(f"--- {node} (exit code {code}):\n{result.log_tail(node)}")
        return
    console.print(summary_text(result.summary))
    failed = {n: c for n, c in result.exit_codes.items() if c not in (0, None, -2)}
    for node, code in failed.items():
        console.print(f"[yellow]{node} exited with code {code}[/]; last lines:\n{result.log_tail(node)}")
    if json_out is not None:
        json_out.write_text(json.dumps(result.summary, indent=2))


def _report_bag(console, bag_dir: Path, result) -> None:
    """Where the run went; a bag left unfinished (recorder killed) is finalised, the loss said."""
    from ..record import Bag, BagError, recover

    try:
        bag = Bag(bag_dir)
    except BagError as e:
        console.print(f"[red]no bag:[/] {e}")
        return
    if not bag.finished:
        console.print(f"[yellow]the recorder did not close its bag[/] (exit code "
                      f"{result.exit_codes.get('recorder')}): recovering it")
        console.print(recover(bag_dir).text())
        return
    counts = bag.message_counts()
    console.print(f"recorded {sum(counts.values())} messages to {bag_dir} "
                  f"({', '.join(f'{t} {n}' for t, n in counts.items())})")


def register(app: typer.Typer) -> None:
    app.command("twin")(twin)
