"""Benchmark of the site assessment pass: records per second and peak memory.

Generates SYNTHETIC hindcasts (NetCDF, the demo generator with more points) of
~2.5 and ~5 million hourly records, then times `assess_file` on each in a fresh
process (read + port selection + QC + statistics + J; two passes with the
outlier test, one without) and reports the child's peak RSS, so that memory
independence of file size shows as equal peaks. Also times the text readers.

    PYTHONPATH=. python benchmarks/bench_site.py [--points-per-port 31] [--years 3]
                                                [--flux-only] [--mhkit-python PATH]
Target (issue 4): >= 2 million records/s on 2 cores, memory independent of size.

Baseline (issue 19), in the same run: the energy flux J of a sample of sea states (Hm0, Tp,
depth) by MHKiT (``mhkit.wave.resource.pierson_moskowitz_spectrum`` + ``energy_flux``, run by
``--mhkit-python``, default this interpreter) against :func:`oswec_ros.site.energy.energy_flux`;
records/s of each, their ratio and the largest difference in J. Without MHKiT the baseline is a
plain numpy/scipy spectrum + dispersion relation + group velocity per record, and it says so.
The 1-minute load average is printed at the start.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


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


FLUX_RECORDS, FLUX_BINS, RHO, G = 400, 200, 1025.0, 9.81

MHKIT_CHILD = r"""
import json, sys, time
import numpy as np
try:
    from mhkit.wave.resource import energy_flux, pierson_moskowitz_spectrum
except ImportError as e:
    print(json.dumps({"error": str(e)})); sys.exit(0)
hm0, tp, depth = np.load(sys.argv[1]).T
f = np.linspace(0.02, 1.0, int(sys.argv[2]))  # [Hz]
def one(i):
    spectrum = pierson_moskowitz_spectrum(f, tp[i], hm0[i])
    return float(np.asarray(energy_flux(spectrum, depth[i], rho=float(sys.argv[3]), g=float(sys.argv[4]))).ravel()[0])
one(0)
t0 = time.perf_counter()
j = [one(i) for i in range(hm0.size)]
import mhkit
print(json.dumps({"seconds": time.perf_counter() - t0, "flux": j, "version": mhkit.__version__}))
"""


def flux_sample(n: int, seed: int = 0):
    """n sea states: Hm0 0.3-4 m, Tp 3-12 s, depth 5-50 m (seeded)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.3, 4.0, n), rng.uniform(3.0, 12.0, n), rng.uniform(5.0, 50.0, n)])


def numpy_flux(hm0, tp, depth, bins: int):
    """The plain numpy/scipy baseline, record by record: PM spectrum on a frequency grid, the
    dispersion relation by scipy's Newton solver, group velocity, trapezoidal J [W/m]."""
    from scipy.integrate import trapezoid
    from scipy.optimize import newton

    from oswec_ros.waves import pierson_moskowitz

    out = np.empty(hm0.size)
    w = 2 * np.pi * np.linspace(0.02, 1.0, bins)
    for i in range(hm0.size):
        s = pierson_moskowitz(w, hm0[i], tp[i])
        k = newton(lambda k: G * k * np.tanh(k * depth[i]) - w * w, w * w / G)
        kh = k * depth[i]
        cg = 0.5 * (w / k) * (1 + 2 * kh / np.sinh(2 * kh))
        out[i] = RHO * G * trapezoid(cg * s, w)
    return out


def flux_baseline(mhkit_python: str, repeat: int = 3) -> None:
    """J of a sample by oswec_ros (vectorised) against MHKiT, or the numpy/scipy baseline."""
    from oswec_ros.site.energy import energy_flux

    sample = flux_sample(FLUX_RECORDS)
    hm0, tp, depth = sample.T
    energy_flux(hm0, tp, depth, rho=RHO, g=G)  # the similarity table, once per shape
    ours = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        j_ours = energy_flux(hm0, tp, depth, rho=RHO, g=G)
        ours.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:
        np.save(Path(tmp) / "sample.npy", sample)
        out = subprocess.run([mhkit_python, "-c", MHKIT_CHILD, str(Path(tmp) / "sample.npy"), str(FLUX_BINS),
                              str(RHO), str(G)], capture_output=True, text=True)
    result = json.loads(out.stdout.strip().splitlines()[-1]) if out.returncode == 0 and out.stdout.strip() \
        else {"error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "no output"}
    if "error" in result:
        t0 = time.perf_counter()
        j_base = numpy_flux(hm0, tp, depth, FLUX_BINS)
        seconds, name = time.perf_counter() - t0, (f"plain numpy/scipy (MHKiT not importable by {mhkit_python}: "
                                                   f"{result['error']})")
    else:
        j_base, seconds, name = np.array(result["flux"]), result["seconds"], f"MHKiT {result['version']}"
    t_ours = statistics.median(ours)
    diff = np.max(np.abs(j_ours / j_base - 1.0))
    print(f"energy flux J of {FLUX_RECORDS} sea states (PM, Hm0 0.3-4 m, Tp 3-12 s, depth 5-50 m):")
    print(f"  oswec_ros site.energy.energy_flux: {FLUX_RECORDS / t_ours:14,.0f} records/s (median of {repeat})")
    print(f"  baseline, {name}, {FLUX_BINS} frequencies per record: {FLUX_RECORDS / seconds:10,.0f} records/s")
    print(f"  ratio {seconds / t_ours:,.0f}x; largest |J / J_baseline - 1| = {100 * diff:.2f} %")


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
    p.add_argument("--flux-only", action="store_true", help="only the energy-flux baseline")
    p.add_argument("--mhkit-python", default=sys.executable, help="a Python interpreter that has MHKiT")
    args = p.parse_args()
    load = os.getloadavg()
    print(f"site benchmark: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start")
    flux_baseline(args.mhkit_python)
    if args.flux_only:
        return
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
