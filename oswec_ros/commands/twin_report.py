"""What ``oswec twin`` prints after a run: the summary, the nodes' faults, the bag (recovered when
its recorder did not close it)."""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

from rich.markup import escape

DISK_FULL = os.strerror(errno.ENOSPC)  # "No space left on device", as a node's traceback says it


def report(console, result, json_out: Path | None) -> None:
    from ..run import summary_text

    if result.summary is None:
        console.print("[red]the run produced no summary[/]" + (f": {result.problem}" if result.problem else ""))
        for node, code in result.exit_codes.items():
            console.print(f"--- {node} (exit code {code}):\n{escape(result.log_tail(node))}")
        return
    console.print(summary_text(result.summary))
    if json_out is not None:
        json_out.write_text(json.dumps(result.summary, indent=2))


def node_faults(console, result) -> list[str]:
    """The run's faults: the simulator's counts, and nodes that did not end cleanly (-2: SIGINT)."""
    summary = result.summary or {}
    faults = [f"{count} {kind}" for kind, count in summary.get("faults", {}).items() if count]
    faults += [f"{count} {topic} of another run ignored" for topic, count in summary.get("foreign", {}).items()
               if count]
    for node, code in result.exit_codes.items():
        if code not in (0, None, -2):
            faults.append(f"{node} exited with code {code}")
            if result.summary is not None:  # (without a summary, report showed every log)
                console.print(f"[yellow]{node} exited with code {code}[/]; last lines:\n{escape(result.log_tail(node))}")
    for node in result.teardown_hung:  # nothing lost: said, not counted
        console.print(f"[yellow]{node}: rclpy's teardown hung after the node had finished (its outputs are "
                      f"written); its watchdog ended it. Where it hung:[/]\n{escape(result.log_tail(node, lines=30))}")
    return faults


def _disk_full(result) -> bool:
    return any(DISK_FULL in result.log_tail(node, lines=200) for node in result.exit_codes)


def report_bag(console, bag_dir: Path, result, work_dir: Path) -> tuple[list[str], bool]:
    """Where the run went; a bag left unfinished (recorder killed, disk full) is finalised, the
    loss said; the summary is written beside it. Returns (faults, disk full)."""
    from ..record import Bag, BagError

    disk_full = _disk_full(result)
    if disk_full:
        console.print(f"[red]disk full:[/] {bag_dir} ({DISK_FULL}): the recording stops where the disk did")
    faults = []
    try:
        bag = Bag(bag_dir)
    except BagError as e:
        console.print(f"[red]no bag:[/] {escape(str(e))}")
        return ["no bag"], disk_full
    if not bag.finished:
        console.print(f"[yellow]the recorder did not close its bag[/] (exit code "
                      f"{result.exit_codes.get('recorder')}): recovering it")
        console.print(_recover(bag, work_dir).text())
        faults.append("the recorder did not close its bag")
    else:
        counts = bag.message_counts()
        console.print(f"recorded {sum(counts.values())} messages to {bag_dir} "
                      f"({', '.join(f'{t} {n}' for t, n in counts.items())})")
        lost = int(((bag.metadata or {}).get("rosbag2_bagfile_information", {}).get("custom_data") or {})
                   .get("oswec_ros.lost_messages", 0))
        if lost:
            faults.append(f"{lost} messages lost in the recording")
    if result.summary is not None:
        try:
            (bag_dir / "summary.json").write_text(json.dumps(result.summary, indent=2))
        except OSError as e:
            console.print(f"[red]the summary could not be written beside the bag:[/] {e.strerror}")
            disk_full = disk_full or e.errno == errno.ENOSPC
    return faults, disk_full


def _recover(bag, work_dir: Path):
    """:func:`oswec_ros.record.recover` in place; on a disk without room for the rewritten copy,
    in the work folder, the result then put in place of the unfinished file (whose torn tail is
    dropped: there is no room to keep it)."""
    import dataclasses

    from ..record import recover

    size = bag.mcap_path.stat().st_size
    if shutil.disk_usage(bag.mcap_path.parent).free > 2 * size + 2**20:
        return recover(bag.path)
    copy = work_dir / "recovering" / bag.mcap_path.name
    copy.parent.mkdir()
    shutil.copyfile(bag.mcap_path, copy)
    recovery = recover(copy)
    bag.mcap_path.unlink()
    shutil.copyfile(copy, bag.mcap_path)
    return dataclasses.replace(recovery, path=bag.path, backup=None)
