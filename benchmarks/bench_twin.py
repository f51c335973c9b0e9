"""Benchmark of the ROS 2 twin: lockstep steps/s (three processes, one process), realtime jitter.

Usage: python benchmarks/bench_twin.py [--steps 4000] [--realtime-seconds 30] [--device PATH]
                                      [--standard-topics-only] [--repeats 3]
Targets (issue 6): >= 1000 steps/s with three processes, >= 2000 in one process;
realtime p99 jitter <= 5 ms. Also the cost of the standard_topics node (issue 17): lockstep
steps/s with and without it, runs alternated, medians and their ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from oswec_ros.config import CONFIG_DIR  # noqa: E402
from oswec_ros.nodes import launch  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def config(device: Path, *overrides: str) -> launch.TwinConfig:
    return launch.TwinConfig(CONFIG_DIR / "twin" / "default.yaml", [f"/**.device={device}", *overrides])


def lockstep(device: Path, steps: int, in_process: bool, extra: tuple[str, ...] = ()) -> dict:
    cfg = config(device, f"flap_dynamics.duration={steps * 0.1}")
    work = Path(tempfile.mkdtemp(prefix="bench-twin-"))
    if in_process:
        return launch.run_in_process(cfg, work_dir=work, extra_nodes=extra).summary
    return launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work)),
                                extra_nodes=extra).summary


def standard_topics_cost(device: Path, steps: int, repeats: int) -> None:
    """Lockstep steps/s (separate processes) without and with standard_topics, alternated."""
    rates = {(): [], ("standard_topics",): []}
    for _ in range(repeats):
        for extra in rates:
            rates[extra].append(lockstep(device, steps, in_process=False, extra=extra)["steps_per_second"])
    without, with_ = (statistics.median(r) for r in rates.values())
    print(f"lockstep without standard_topics: {without:8.0f} steps/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in rates[()])})")
    print(f"lockstep with standard_topics:    {with_:8.0f} steps/s (median of {repeats}: "
          f"{', '.join(f'{r:.0f}' for r in rates[('standard_topics',)])})   ratio {with_ / without:.3f}")


def realtime(device: Path, seconds: float) -> dict:
    cfg = config(device, "flap_dynamics.mode=realtime", f"flap_dynamics.duration={seconds}")
    work = Path(tempfile.mkdtemp(prefix="bench-twin-"))
    return launch.run_processes(cfg, work_dir=work, env=launch.ros_environment(log_dir=str(work))).summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--realtime-seconds", type=float, default=30.0)
    ap.add_argument("--device", type=Path, default=REPO / "tests" / "data" / "coarse_device.yaml")
    ap.add_argument("--standard-topics-only", action="store_true", help="only the standard_topics cost")
    ap.add_argument("--repeats", type=int, default=3, help="runs each, with and without standard_topics")
    args = ap.parse_args()
    launch.prepare_hydro({"device": str(args.device)})
    standard_topics_cost(args.device, args.steps, args.repeats)
    if args.standard_topics_only:
        return
    three = lockstep(args.device, args.steps, in_process=False)
    one = lockstep(args.device, args.steps, in_process=True)
    rt = realtime(args.device, args.realtime_seconds)
    print(f"lockstep, three processes: {three['steps_per_second']:8.0f} steps/s "
          f"({three['steps']} steps in {three['wall_time']:.2f} s)   target >= 1000")
    print(f"lockstep, one process:     {one['steps_per_second']:8.0f} steps/s "
          f"({one['steps']} steps in {one['wall_time']:.2f} s)   target >= 2000")
    print(f"realtime jitter over {rt['steps']} steps: p50 {1e3 * rt['jitter_p50']:.2f} ms, "
          f"p99 {1e3 * rt['jitter_p99']:.2f} ms, max {1e3 * rt['jitter_max']:.2f} ms   target p99 <= 5 ms; "
          f"faults {rt['faults']}")


if __name__ == "__main__":
    main()
