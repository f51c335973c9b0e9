"""``oswec replay``: a recorded run again (ROS 2, Rerun), its summary, or its repair.

    oswec replay BAG [--rate 1.0 | --fast] [--topics /flap_state,/power ...] [--wait-for NODE]
                     [--rerun spawn|web|save|connect|URL]   republish over ROS 2 (with /clock)
    oswec replay BAG --summary [--json FILE]                 the run summary from the bag alone
    oswec replay BAG --info                                  topics, counts, provenance
    oswec replay BAG --recover                               finalise the bag of a killed recorder
    oswec replay BAG --no-verify ...                         read a bag whose chunk CRCs fail, as it is

BAG is a bag folder (``bags/<run>``) or its ``.mcap`` file. Exit status: 0, 1 when the
summary does not match the live one, 2 on a bad bag or option (a damaged chunk without
``--no-verify``; ``--recover`` of a bag whose recorder is still running).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer
from rich.markup import escape

MATCH_TOLERANCE = 1e-9  # relative: bag vs live summary figures


def replay(
    bag_path: Path = typer.Argument(..., metavar="BAG", help="Bag folder (bags/<run>) or .mcap file."),
    rate: float = typer.Option(1.0, "--rate", help="Replay speed: 1.0 = simulation time in real time."),
    fast: bool = typer.Option(False, "--fast", help="As fast as possible (ignores --rate)."),
    topics: list[str] = typer.Option([], "--topics", help="Replay only these topics (repeatable, or comma "
                                     "separated); /clock is made when left out."),
    summary: bool = typer.Option(False, "--summary", help="Recompute the run summary from the bag; "
                                 "compare it with the live one (summary.json) when there."),
    json_out: Path = typer.Option(None, "--json", help="With --summary: write it here (JSON)."),
    info: bool = typer.Option(False, "--info", help="Show topics, message counts and provenance."),
    recover_: bool = typer.Option(False, "--recover", help="Finalise the bag of a killed recorder."),
    no_verify: bool = typer.Option(False, "--no-verify", help="Do not check the chunks' CRCs: read a damaged "
                                   "bag as it is."),
    rerun: str = typer.Option(None, "--rerun", help="Also show the replay in Rerun: spawn | web | save "
                              "(<bag>/<run>.rrd) | connect | a gRPC URL."),
    rerun_url: str = typer.Option("", "--rerun-url", help="Viewer URL for --rerun connect."),
    rrd: Path = typer.Option(None, "--rrd", help="With --rerun save: the .rrd file."),
    wait_for: list[str] = typer.Option([], "--wait-for", help="Wait until this node subscribes (repeatable)."),
    domain_id: int = typer.Option(None, help="ROS_DOMAIN_ID (default: the environment's)."),
) -> None:
    """Replay a recorded run over ROS 2 with /clock, recompute its summary, or recover it."""
    from rich.console import Console

    from ..record import Bag, BagError

    console = Console(stderr=True)
    try:
        if recover_:
            _recover(console, bag_path)
            return
        bag = Bag(bag_path, verify=not no_verify)
        if no_verify:
            console.print(f"[yellow]not verifying {bag.mcap_path}[/] (--no-verify): a damaged chunk is read "
                          "as it is, its figures may be wrong")
        if not bag.finished:
            console.print(f"[yellow]{bag.mcap_path} is unfinished[/] (recorder killed?): reading its complete "
                          f"chunks; `oswec replay {bag_path} --recover` finalises it")
        if info:
            _info(bag)
        elif summary:
            _summary(console, bag, json_out)
        else:
            if rate <= 0:
                raise BagError(f"--rate must be > 0 (got {rate})")
            _replay(console, bag, rate=None if fast else rate, topics=_split(topics), wait_for=wait_for,
                    rerun=rerun, rerun_url=rerun_url, rrd=rrd, domain_id=domain_id)
    except (BagError, ValueError, TimeoutError) as e:
        console.print(f"[red]error:[/] {escape(str(e))}")
        raise typer.Exit(2)


def _split(topics: list[str]) -> list[str]:
    return [t.strip() for item in topics for t in item.split(",") if t.strip()]


def _recover(console, bag_path: Path) -> None:
    from ..record import recover
    console.print(recover(bag_path).text())


def _info(bag) -> None:
    types, counts = bag.topic_types(), bag.message_counts()
    print(f"bag {bag.path} ({'finished' if bag.finished else 'UNFINISHED'}), {sum(counts.values())} messages")
    for topic, msgtype in types.items():
        print(f"  {topic:<16} {msgtype:<36} {counts[topic]}")
    print("provenance:")
    for key, value in bag.provenance.items():
        first = value.splitlines()[0] if value else ""
        print(f"  {key:<18} {first[:90]}{' ...' if len(value) > len(first) else ''}")


def _summary(console, bag, json_out: Path | None) -> None:
    from ..record.summary import bag_summary, compare_with_live
    from ..run import summary_text

    s = bag_summary(bag).as_dict()
    console.print(f"summary recomputed from {bag.path} (the bag alone):")
    print(summary_text(s))
    live = bag.live_summary()
    mismatch = False
    if live is not None:
        diffs = compare_with_live(s, live)
        worst = max(diffs, key=diffs.get)
        mismatch = diffs[worst] > MATCH_TOLERANCE
        verdict = "[red]DIFFERS from[/]" if mismatch else "matches"
        console.print(f"{verdict} the live summary ({bag.mcap_path.parent / 'summary.json'}): largest relative "
                      f"difference {diffs[worst]:.2g} ({worst}) over {len(diffs)} figures")
        s["compared_with_live"] = diffs
    if json_out is not None:
        json_out.write_text(json.dumps(s, indent=2))
    if mismatch:
        raise typer.Exit(1)


def _replay(console, bag, *, rate, topics, wait_for, rerun, rerun_url, rrd, domain_id) -> None:
    import os

    from .. import viz
    from ..nodes.replay import open_player  # the ROS 2 side, imported only to publish
    from .progress import progress_bar

    if domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    target = viz.RerunTarget.parse(rerun, rerun_url) if rerun else None
    with open_player(bag, topics=topics or None) as player:
        watcher = _rerun_watcher(console, bag, target, rrd) if target is not None else None
        if wait_for:
            player.wait_for(wait_for)
        console.print(f"replaying {bag.path} ({'as fast as possible' if rate is None else f'rate {rate}'}, "
                      f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')})")
        with progress_bar(console) as progress:
            stats = player.play(rate, progress=progress, observer=watcher)
        if watcher is not None:
            watcher.close()
        console.print(stats.text())
        if watcher is not None and watcher.viewer is not None and watcher.viewer.web_url:
            watcher.viewer.serve(lambda text: console.print(text, soft_wrap=True))


class _RerunWatcher:
    """Feeds the replayed messages to Rerun as they go out (sent every 0.1 s of wall time); an
    array run's every flap (``/flap_N/flap_state``, ``/flap_N/power``)."""

    def __init__(self, bag, rec, viewer):
        from .. import viz
        self.bag, self.rec, self.viewer = bag, rec, viewer
        self.logger, self.logs = viz.TwinLogger(rec), viz.logs
        self.last_send = time.monotonic()

    def __call__(self, raw) -> None:
        if self.logs(raw.topic):
            self.logger.add(raw.topic, self.bag.decode(raw))
        if time.monotonic() - self.last_send > 0.1:
            self.logger.flush()
            self.last_send = time.monotonic()

    def close(self) -> None:
        self.logger.flush()
        self.rec.flush(timeout_sec=10.0)
        self.rec.disconnect()


def _rerun_watcher(console, bag, target, rrd: Path | None) -> _RerunWatcher:
    from .. import viz

    scene = viz.scene_from_bag(bag)  # (an array run's: its flaps at their centres)
    viewer, url = target.start()
    if target.kind == "save":
        path = rrd or bag.mcap_path.parent / f"{bag.name}.rrd"
        rec = viz.open_recording(bag.name, "save", rrd_path=path, scene=scene)
        console.print(f"Rerun recording: {path}")
    else:
        rec = viz.open_recording(bag.name, "connect", url=url, scene=scene)
        if viewer is not None and viewer.web_url:
            console.print(f"Rerun web viewer: {viewer.web_url}")
    if scene is not None:
        viz.log_scene(rec, scene)
    return _RerunWatcher(bag, rec, viewer)


def register(app: typer.Typer) -> None:
    app.command("replay")(replay)
