"""Benchmark of the command line's start: wall time of ``oswec --help`` beside a bare interpreter's.

Usage: python benchmarks/bench_cli.py [--repeats 5]
Target (issue 24): ``oswec --help`` loads no heavy library (numba, scipy, pandas, xarray,
capytaine; checked by tests/test_structure.py), so it costs about a bare ``python -c pass``,
less than ``import numpy``.

Each is a fresh process (what a user waits for); the three commands alternate within a repeat
(the same machine state for each), and each figure is the median of the repeats.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def oswec_command() -> list[str]:
    """The ``oswec`` console script of this interpreter's environment (else the module)."""
    script = Path(sys.executable).parent / "oswec"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "oswec_ros.cli"]


COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    'python -c "import numpy"': [sys.executable, "-c", "import numpy"],
    "oswec --help": [*oswec_command(), "--help"],
}


def wall_time(command: list[str]) -> float:
    """[s] from start to exit of ``command``, its output discarded."""
    start = time.perf_counter()
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each command (median)")
    args = parser.parse_args(argv)
    for command in COMMANDS.values():  # once unmeasured: the files in the page cache for every repeat
        wall_time(command)
    times = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        for name, command in COMMANDS.items():
            times[name].append(wall_time(command))
    load = os.getloadavg()
    print(f"median wall time of {args.repeats} fresh processes each (load {load[0]:.2f} at the end, "
          f"{os.cpu_count()} cores):")
    for name, samples in times.items():
        print(f"  {name:<26} {1e3 * statistics.median(samples):7.0f} ms  "
              f"(min {1e3 * min(samples):.0f}, max {1e3 * max(samples):.0f})")
    ratio = statistics.median(times["oswec --help"]) / statistics.median(times["python -c pass"])
    print(f"oswec --help / python -c pass: {ratio:.1f}")


if __name__ == "__main__":
    main()
