"""Benchmark of recording and replay: lockstep steps/s with and without the recorder, replay --fast.

Usage: python benchmarks/bench_record.py [--steps 4000] [--repeats 5] [--device PATH]
Targets (issue 7): the recorder slows the lockstep twin by 10 % or less; replay at --fast
republishes >= 20,000 messages/s.

Runs with and without the recorder alternate (same machine state for both); the slowdown is
the median of the pairs'. Replay is timed to no subscriber and to a recorder recording the replay (which must then hold
every message).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from oswec_ros.config import CONFIG_DIR  # noqa: E402
from oswec_ros.nodes import launch  # noqa: E402
from oswec_ros.record import Bag  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def lockstep(device: Path, steps: int, *, record: Path | None, in_process: bool) -> float:
    """Steps/s of one lockstep run (the run's own figure: stepping only, not the start-up)."""
    overrides = [f"/**.device={device}", f"flap_dynamics.duration={steps * 0.1}"]
    extra = ()
    if record is not None:
        overrides.append(f"recorder.bag={record}")
        extra = ("recorder",)
    cfg = launch.TwinConfig(CONFIG_DIR / "twin" / "default.yaml", overrides)
    work = Path(tempfile.mkdtemp(prefix="bench-record-"))
    if in_process:
        run = launch.run_in_process(cfg, work_dir=work, extra_nodes=extra)
    else:
        run = launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work)),
                                   extra_nodes=extra)
    assert run.summary and run.summary["complete"], run.log_tail("flap_dynamics")
    return run.summary["steps_per_second"]


def overhead(device: Path, steps: int, repeats: int, in_process: bool, bags: Path) -> tuple[list, list]:
    """Steps/s without and with the recorder, alternating, ``repeats`` pairs."""
    plain, recorded = [], []
    for i in range(repeats):
        plain.append(lockstep(device, steps, record=None, in_process=in_process))
        recorded.append(lockstep(device, steps, record=bags / f"{'ip' if in_process else 'mp'}{i}",
                                 in_process=in_process))
    return plain, recorded


def report_overhead(where: str, plain: list, recorded: list) -> None:
    """The median of the pairs' slowdowns (each pair ran back to back, so it shares the machine's
    state), and their range: on a shared 2-core VM single runs scatter by +-15 %."""
    slowdowns = sorted(100 * (1 - r / p) for p, r in zip(plain, recorded))
    print(f"lockstep, {where} without recorder {statistics.median(plain):7.0f} steps/s, with "
          f"{statistics.median(recorded):7.0f} steps/s: {statistics.median(slowdowns):+5.1f} % slower "
          f"(median of {len(slowdowns)} pairs, range {slowdowns[0]:+.1f} .. {slowdowns[-1]:+.1f} %)"
          f"   target <= 10 %")


def replay_rate(bag: Path, device: Path, with_recorder: bool, work: Path) -> float:
    """Messages/s of a --fast replay (the Player `oswec replay` uses), timed over the publishing."""
    from oswec_ros.nodes.replay import replay

    recorder = None
    if with_recorder:
        recorder = subprocess.Popen(
            [sys.executable, "-m", "oswec_ros.nodes.recorder", "--ros-args", "-p", f"bag:={work / 'replayed'}",
             "-p", f"device:={device}", "-p", "stop_with_clock:=true"],
            env=launch.ros_environment(log_dir=str(work)), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        stats = replay(Bag(bag), rate=None, wait_for=("recorder",) if with_recorder else ())
    finally:
        if recorder is not None:
            recorder.wait(timeout=120)
    if with_recorder:
        assert sum(Bag(work / "replayed").message_counts().values()) == stats.messages, "the recorder lost some"
    return stats.rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--device", type=Path, default=REPO / "tests" / "data" / "coarse_device.yaml")
    args = ap.parse_args()
    # one ROS domain for the whole benchmark (the replays run in this process)
    os.environ["ROS_DOMAIN_ID"] = launch.ros_environment()["ROS_DOMAIN_ID"]
    launch.prepare_hydro({"device": str(args.device)})
    bags = Path(tempfile.mkdtemp(prefix="bench-record-bags-"))
    for in_process in (False, True):
        plain, rec = overhead(args.device, args.steps, args.repeats, in_process, bags)
        report_overhead("one process  " if in_process else "4 processes  ", plain, rec)
    bag = bags / "mp0"
    n = sum(Bag(bag).message_counts().values())
    for with_recorder in (False, True):
        rate = replay_rate(bag, args.device, with_recorder, bags)
        who = "a recorder recording it" if with_recorder else "no subscriber"
        print(f"replay --fast of {n} messages to {who}: {rate:9.0f} messages/s   target >= 20000")


if __name__ == "__main__":
    main()
