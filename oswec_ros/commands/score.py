"""``oswec score``: a PTO controller's scorecard against the theoretical limits.

    oswec score --controller SPEC [--controller-param k=v ...] [--seas config/score/seas.yaml]
                [--limits config/score/limits.yaml] [--device FILE] [--headless] --out reports/score/NAME
    oswec score --compare DIR [DIR ...]

Runs the controller through the lockstep twin (``oswec twin --controller SPEC``, recorded to
``NAME/bags/<sea>/``; the plant holds every command to the limits file's torque limit) or, with
``--headless``, with :func:`oswec_ros.chain.simulate` (the same numbers, without ROS), in every
sea of the seas file, and writes score.json, score.md and PNG plots (docs/control.md).
``--compare`` ranks reports by their mean ratio to the unconstrained limit. Exit status 2 on
bad input, 1 when a run fails or is incomplete (its twin output is printed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from ..config import CONFIG_DIR, resolve_data_path
from ..control.wecccomp import DEFAULT_EFFICIENCY

HELP = "Score a PTO controller in a fixed set of sea states against the theoretical limits."


class TwinRunner:
    """Runs one sea of the scorecard through the lockstep twin, as ``oswec twin`` does (the same
    :class:`oswec_ros.commands.twin.TwinCommand`), recorded under ``bags``; a run that is not
    complete and fault-free is a :class:`ScoreRunError` carrying the twin's output."""

    def __init__(self, device: Path, bags: Path, controller_params: list[str]):
        self.device, self.bags, self.pairs = device, bags, controller_params

    def __call__(self, hydro, sea, wave, name, spec, params, limits, total, dt):
        import io
        import json
        import math
        import shutil
        import tempfile

        import xarray as xr
        from rich.console import Console

        from ..control.score import ScoredRun
        from .twin import DEFAULT_CONFIG, EXIT_FAULTS, Stopped, TwinCommand, controller_overrides, reserve_bag_folder

        log = Console(file=io.StringIO(), width=200)
        work = Path(tempfile.mkdtemp(prefix="oswec-score-"))
        overrides = [f"/**.device={self.device.resolve()}", f"/**.dt={dt}", f"flap_dynamics.duration={total}",
                     f"flap_dynamics.output_path={work / 'series.nc'}", "flap_dynamics.mode=lockstep"]
        overrides += [f"sea_state.wave.{k}={json.dumps(v)}" for k, v in sea.model_dump().items()]
        for field in ("torque_limit", "stroke_limit"):  # the plant's limits, told the controller (0 = none)
            value = getattr(limits, field)
            overrides.append(f"/**.{field}={value if math.isfinite(value) else 0.0}")
        overrides += controller_overrides(spec, self.pairs, False)
        bag = self.bags / name
        try:
            reserve_bag_folder(log, bag)
            code = TwinCommand(log, DEFAULT_CONFIG, name, bag, None, False, False).execute(
                overrides, None, work / "summary.json", False, Stopped())
        except typer.Exit as e:
            code = e.exit_code
        try:
            summary = json.loads((work / "summary.json").read_text()) if code in (0, EXIT_FAULTS) else {}
            if not _clean_plant_run(summary):
                raise ScoreRunError(f"sea {name!r}: the twin run failed (exit status {code}):\n"
                                    f"{log.file.getvalue()}")
            with xr.open_dataset(work / "series.nc") as ds:
                dataset = ds.load()
        finally:
            shutil.rmtree(work, ignore_errors=True)
        note = "" if code == 0 else _faults_line(log.file.getvalue())
        c = summary["controller"]
        return ScoredRun(dataset, summary["run"]["mean_power"], c["compute_time_mean"], c["compute_time_max"],
                         bag=str(bag), note=note)


def _clean_plant_run(summary: dict) -> bool:
    """A complete run whose plant saw no fault (its recording may still have lost messages: the
    score is computed from the plant's own time series, the loss is noted)."""
    return bool(summary) and summary["complete"] and not any(summary["faults"].values()) \
        and not any((summary.get("foreign") or {}).values())


def _faults_line(output: str) -> str:
    """The twin's 'completed with faults' line, on one line."""
    text = " ".join(output.split())
    start = text.find("the run completed with faults:")
    return text[start:text.find("(exit status", start)].strip() if start >= 0 else "faults (see the bag)"


class ScoreRunError(RuntimeError):
    """A scorecard run that did not complete cleanly."""


def run(controller: Optional[str], params: list[str], seas: Path, limits_file: Path, device: Optional[Path],
        out: Optional[Path], compare: list[Path], cache_dir: Optional[Path] = None, headless: bool = False,
        efficiency: float = DEFAULT_EFFICIENCY) -> int:
    """Do the work of the command; returns the exit code."""
    from rich.console import Console
    from rich.table import Table

    from .. import hydro as hydro_pkg
    from ..config import ConfigError, load_device
    from ..control import ControllerError, parse_params
    from ..control.score import headless_runner, markdown, rank, read_limits, score_controller, write_report
    from ..dynamics import DivergenceError

    err, con = Console(stderr=True), Console()
    try:
        if compare:
            table = Table(title="oswec score --compare")
            for col in ("rank", "controller", "WECCCOMP score [kW]", "/ unconstrained", "/ constrained", "report"):
                table.add_column(col)
            for i, (name, ec, ru, rc, d) in enumerate(rank(compare), 1):
                table.add_row(str(i), name, "n/a" if ec != ec else f"{ec / 1e3:.4g}", f"{ru:.3f}", f"{rc:.3f}", d)
            con.print(table)
            return 0
        if controller is None or out is None:
            raise ValueError("oswec score needs --controller SPEC and --out DIR (or --compare DIR ...)")
        pairs, params = list(params), parse_params(params)
        limits, limits_device = read_limits(limits_file)
        dev_path = device or (resolve_data_path(limits_device) if limits_device else None)
        if dev_path is None:
            raise ValueError(f"{limits_file}: no 'device' and no --device")
        dev = load_device(dev_path)
        h = hydro_pkg.get_hydro(dev, cache_dir=cache_dir)
        if not headless and (Path(out) / "bags").exists():
            raise ValueError(f"{Path(out) / 'bags'} exists (a previous scorecard's recorded runs): remove it "
                             "or choose another --out")
        runner = headless_runner if headless else TwinRunner(Path(dev_path), Path(out) / "bags", pairs)
        if not 0 < efficiency <= 1:
            raise ValueError(f"--efficiency {efficiency}: must be in (0, 1]")
        runs = score_controller(h, controller, params, seas, limits, runner=runner, efficiency=efficiency,
                                on_sea=lambda i, n, sc, r: err.print(
                                    f"[{i}/{n}] {sc.sea}: mean power {sc.mean_power / 1e3:.4g} kW, "
                                    f"{sc.ratio_unconstrained:.3f} of the limit" + (f" [yellow]({r.note})[/]" if r.note else "")))
    except (ConfigError, ControllerError, ValueError) as e:
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 2
    except (DivergenceError, ScoreRunError) as e:
        err.print(f"[red]error:[/] {escape(str(e))}")
        return 1
    doc = write_report(Path(out), controller, params, limits, runs, dev.name,
                       runner="headless (chain.simulate)" if headless else "lockstep twin (oswec twin)",
                       efficiency=efficiency)
    con.print(markdown(doc))
    return 0


def command(
    controller: Optional[str] = typer.Option(None, "--controller", help="built-in name, file.py:Class or module:Class"),
    controller_param: list[str] = typer.Option([], "--controller-param", help="KEY=VALUE (repeatable)"),
    seas: Path = typer.Option(CONFIG_DIR / "score" / "seas.yaml", "--seas", help="the sea states (YAML)"),
    limits: Path = typer.Option(CONFIG_DIR / "score" / "limits.yaml", "--limits",
                                help="the PTO limits and device (YAML)"),
    device: Optional[Path] = typer.Option(None, "--device", help="device YAML (default: the limits file's)"),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="report folder, e.g. reports/score/NAME"),
    compare: list[Path] = typer.Option([], "--compare", help="report folders to rank (repeatable)"),
    cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="hydro cache folder"),
    headless: bool = typer.Option(False, "--headless", help="run chain.simulate instead of the lockstep twin "
                                  "(the same numbers, no ROS, no bags)"),
    efficiency: float = typer.Option(DEFAULT_EFFICIENCY, "--efficiency",
                                     help="PTO efficiency of WECCCOMP's criterion: absorbed x eta, supplied / eta [-]"),
) -> None:
    """Score a PTO controller in a fixed set of sea states against the theoretical limits."""
    code = run(controller, controller_param, seas, limits, device, out, compare, cache_dir, headless, efficiency)
    if code:
        raise typer.Exit(code)


def register(app: typer.Typer) -> None:
    """Add ``score`` to the main ``oswec`` app."""
    app.command("score", help=HELP)(command)
