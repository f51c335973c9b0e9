"""Benchmark of the hydro database: BEM sweep time and peak memory, cache hit time.

    python benchmarks/bench_hydro.py [--n-omega 40] [--sizes 1.0 0.5]

For the reference device (config/devices/wecsim_oswec.yaml) at two
resolutions (panel size 1.0 m ~ 500 panels, 0.5 m ~ 2000 panels), each sweep
runs in a fresh child process (so peak memory is that sweep's own), into a
temporary cache; then the cache hit is timed in another fresh process
(import included). Targets on the 2-core machines: 2000-panel sweep <= 60 s,
peak memory < 2 GB, cache hit < 1 s.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
from oswec_ros.config import load_device
from oswec_ros.hydro import get_hydro
dev = load_device(sys.argv[1])
dev = dev.model_copy(update={"hydro": dev.hydro.model_copy(update={"panel_size": float(sys.argv[2]),
                                                                   "n_omega": int(sys.argv[3])})})
h = get_hydro(dev, cache_dir=sys.argv[4])
m = h.meta
ru = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": ru.ru_utime + ru.ru_stime, "cache_hit": m["cache_hit"], "panels": m.get("nb_panels"),
                  "lid": m.get("nb_lid_panels"), "solve_s": m.get("time_solve_s"), "total_s": m.get("time_total_s"),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "ogilvie": m.get("ogilvie_error_added_mass"), "T_n": m.get("natural_period_s")}))
"""


def child(device, ps, n_omega, cache):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", CHILD, str(device), str(ps), str(n_omega), str(cache)],
                         capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default=str(ROOT / "config" / "devices" / "wecsim_oswec.yaml"))
    p.add_argument("--n-omega", type=int, default=40)
    p.add_argument("--sizes", type=float, nargs="+", default=[1.0, 0.5])
    args = p.parse_args(argv)
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"hydro benchmark: {args.device}, {args.n_omega} frequencies + omega = inf, head seas, "
          f"7 radiating dofs, lid, symmetry; {os.cpu_count()} cores, load average {load:.2f} at start")
    print(f"{'panel m':>8} {'panels':>7} {'lid':>5} {'sweep s':>8} {'total s':>8} {'CPU s':>7} {'peak MB':>8} "
          f"{'hit s':>6} {'Ogilvie %':>9} {'T_n s':>6}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for ps in args.sizes:
            r = child(args.device, ps, args.n_omega, tmp)
            hit = child(args.device, ps, args.n_omega, tmp)
            assert hit["cache_hit"] and not r["cache_hit"]
            rows.append((ps, r, hit))
            print(f"{ps:8.2f} {r['panels']:7d} {r['lid']:5d} {r['solve_s']:8.1f} {r['total_s']:8.1f} {r['cpu_s']:7.1f} "
                  f"{r['peak_rss_mb']:8.0f} {hit['total_s']:6.3f} {100 * r['ogilvie']:9.2f} {r['T_n']:6.2f}")
    print("cache hit: get_hydro() time in a fresh process (reads the HDF5 only); "
          "the process's wall time including imports was "
          + ", ".join(f"{h['wall_s']:.2f} s" for _, _, h in rows))
    try:
        load_end = os.getloadavg()[0]
    except OSError:
        load_end = float("nan")
    print(f"load average at the end {load_end:.2f}: wall times scale with the load of other jobs; "
          f"CPU s (user + system, both cores) hardly depends on it; on an idle 2-core machine the "
          f"wall time is ~CPU s / 1.6 (measured 163 % CPU use at 1484 panels)")
    big = max(rows, key=lambda x: x[1]["panels"])
    ok = big[1]["total_s"] <= 60 and all(r["peak_rss_mb"] < 2048 for _, r, _ in rows) and \
        all(h["total_s"] < 1 for _, _, h in rows)
    print(f"targets (<= 60 s at {big[1]['panels']} panels, < 2 GB, hit < 1 s): {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
