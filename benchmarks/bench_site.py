"""Benchmark of the site assessment pass: records per second and peak memory.

Generates SYNTHETIC hindcasts (NetCDF, the demo generator with more points) of
~2.5 and ~5 million hourly records, then times `assess_file` on each in a fresh
process (read + port selection + QC + statistics + J; two passes with the
outlier test, one without) and reports the child's peak RSS, so that memory
independence of file size shows as equal peaks. Also times the text readers.

    PYTHONPATH=. python benchmarks/bench_site.py [--points-per-port 31] [--years 3]
Target (issue 4): >= 2 million records/s on 2 cores, memory independent of size.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _child_generate(path: str, points: int, years: int) -> None:
    from oswec_ros.config import load_sites
    from oswec_ros.site.synthetic import synthetic_hindcast, write_hindcast

    ds = synthetic_hindcast(load_sites(), years=years, points_per_port=points, outside_points=3)
    write_hindcast(ds, path)
    print(json.dumps({"records": ds.sizes["point"] * ds.sizes["time"]}))


def _child_assess(path: str, outlier: bool, fmt: str | None) -> None:
    from oswec_ros.config import load_sites
    from oswec_ros.site import assess_file

    sites = load_sites()
    assess_file(path, fmt, sites, outlier_sigma=None, reader_options={"chunk_size": 1000})  # warm-up
    before_mb = _rss_mb()
    t0, c0 = time.perf_counter(), time.process_time()
    res = assess_file(path, fmt, sites, outlier_sigma=5.0 if outlier else None)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"records": res.meta["records_read"], "seconds": dt, "cpu": cpu,
                      "peak_mb": peak_mb, "before_mb": before_mb}))


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def _run(*args) -> dict:
    out = subprocess.run([sys.executable, __file__, *map(str, args)], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _csv_copy(nc: Path, csv: Path, n: int) -> None:
    """The first n records of the NetCDF file as a generic CSV (for the text-reader rate)."""
    from oswec_ros.site import iter_hindcast

    chunk = next(iter_hindcast(nc, chunk_size=n))
    chunk[["time", "lon", "lat", "depth", "hs", "tp", "direction", "point_id"]].to_csv(csv, index=False)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--points-per-port", type=int, default=31)
    p.add_argument("--years", type=int, default=3)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for scale in (1, 2):
            path = Path(tmp) / f"bench_{scale}.nc"
            n = _run("--generate", path, args.points_per_port, args.years * scale)["records"]
            size_mb = path.stat().st_size / 1e6
            for outlier in (True, False):
                r = _run("--assess", path, int(outlier), "netcdf")
                rows.append((f"netcdf x{scale}", n, size_mb, outlier, r))
        csv = Path(tmp) / "bench.csv"
        _csv_copy(Path(tmp) / "bench_1.nc", csv, 1_000_000)
        rows.append(("csv (1M)", 1_000_000, csv.stat().st_size / 1e6, False, _run("--assess", csv, 0, "csv")))
    with open("/proc/loadavg") as f:
        load = f.read().split()[0]
    print(f"site assess benchmark (2 cores shared, load average {load}); memory: peak RSS of the "
          "child and its growth over the RSS before the timed pass")
    print(f"{'input':<12} {'records':>11} {'file MB':>8} {'QC':>7} {'wall s':>7} {'records/s':>11} "
          f"{'per CPU s':>11} {'peak MB':>8} {'growth':>7}")
    for name, n, size, outlier, r in rows:
        print(f"{name:<12} {n:>11,} {size:>8.1f} {('2 pass' if outlier else '1 pass'):>7} "
              f"{r['seconds']:>7.2f} {n / r['seconds']:>11,.0f} {n / r['cpu']:>11,.0f} "
              f"{r['peak_mb']:>8.0f} {r['peak_mb'] - r['before_mb']:>7.0f}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--generate":
        _child_generate(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))
    elif len(sys.argv) > 1 and sys.argv[1] == "--assess":
        _child_assess(sys.argv[2], bool(int(sys.argv[3])), sys.argv[4])
    else:
        main()
