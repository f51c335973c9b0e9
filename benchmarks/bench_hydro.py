"""Benchmark of the hydro database: BEM sweep time and peak memory, cache hit time.

    python benchmarks/bench_hydro.py [--n-omega 40] [--sizes 1.0 0.5]

For the reference device (config/devices/wecsim_oswec.yaml) at two
resolutions (panel size 1.0 m ~ 500 panels, 0.5 m ~ 2000 panels), each sweep
runs in a fresh child process (so peak memory is that sweep's own), into a
temporary cache; then the cache hit is timed in another fresh process
(import included). Targets on the 2-core machines: 2000-panel sweep <= 60 s,
peak memory < 2 GB, cache hit < 1 s.

Baseline (issue 19), in the same run: the project's BEM sweep (:func:`oswec_ros.hydro.bem.run_bem`)
against plain Capytaine on the same mesh and the same problems (the body of
:func:`oswec_ros.hydro.bem.make_body`, 7 radiating dofs + diffraction at each frequency and
omega = inf, ``cpt.BEMSolver().solve_all`` with its default Green function, then
``cpt.assemble_dataset``), each in a fresh process, ``--baseline-repeat`` alternating runs:
wall time, CPU time, peak memory and the ratio. The frequencies are ``--baseline-omegas`` from
1 to 5 rad/s, where capytaine's default finite-depth Green function works (it fails at the
lowest kh, which the project falls back from). The 1-minute load average is printed at the start.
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


BASELINE_CHILD = r"""
import json, resource, sys, time
import numpy as np
from oswec_ros.config import load_device
from oswec_ros.hydro.bem import ALL_DOFS, make_body, run_bem
from oswec_ros.hydro.geometry import build_geometry
dev = load_device(sys.argv[1])
dev = dev.model_copy(update={"hydro": dev.hydro.model_copy(update={"panel_size": float(sys.argv[2])})})
w = np.linspace(1.0, 5.0, int(sys.argv[3]))
geometry = build_geometry(dev)
t0, c0 = time.perf_counter(), time.process_time()
if sys.argv[4] == "project":
    run_bem(dev, geometry, omega=w)
else:
    import capytaine as cpt
    body = make_body(dev, geometry)
    common = dict(water_depth=dev.water_depth, rho=dev.hydro.rho, g=dev.hydro.g)
    problems = [cpt.RadiationProblem(body=body, radiating_dof=d, omega=om, **common)
                for om in [np.inf, *w] for d in ALL_DOFS]
    problems += [cpt.DiffractionProblem(body=body, wave_direction=0.0, omega=om, **common) for om in w]
    cpt.assemble_dataset(cpt.BEMSolver().solve_all(problems, keep_details=False), hydrostatics=False)
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                  "panels": geometry.nb_panels,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def baseline(device, panel_size: float, n_omega: int, repeat: int) -> None:
    """The project's sweep against plain Capytaine, same mesh and problems, alternating fresh processes."""
    import statistics

    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    runs = {"project": [], "plain": []}
    for _ in range(repeat):
        for which in runs:
            out = subprocess.run([sys.executable, "-c", BASELINE_CHILD, str(device), str(panel_size),
                                  str(n_omega), which], capture_output=True, text=True, env=env, check=True)
            runs[which].append(json.loads(out.stdout.strip().splitlines()[-1]))
    med = {k: {f: statistics.median(r[f] for r in v) for f in ("wall_s", "cpu_s", "peak_rss_mb")}
           for k, v in runs.items()}
    panels = runs["project"][0]["panels"]
    print(f"BEM at panel size {panel_size} m ({panels} panels), {n_omega} frequencies 1-5 rad/s + inf, "
          f"7 radiating dofs + diffraction; medians of {repeat} alternating fresh processes:")
    for k, label in (("project", "oswec_ros run_bem"), ("plain", "plain Capytaine solve_all")):
        m, each = med[k], ", ".join(f"{r['wall_s']:.1f}" for r in runs[k])
        print(f"  {label:26s} wall {m['wall_s']:7.1f} s, CPU {m['cpu_s']:7.1f} s, peak {m['peak_rss_mb']:6.0f} MB "
              f"(each: {each} s)")
    print(f"  ratio (plain / project): wall {med['plain']['wall_s'] / med['project']['wall_s']:.2f}x, "
          f"CPU {med['plain']['cpu_s'] / med['project']['cpu_s']:.2f}x, "
          f"memory {med['plain']['peak_rss_mb'] / med['project']['peak_rss_mb']:.2f}x")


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
    p.add_argument("--baseline-size", type=float, default=1.0, help="panel size of the Capytaine baseline [m]")
    p.add_argument("--baseline-omegas", type=int, default=8)
    p.add_argument("--baseline-repeat", type=int, default=3)
    p.add_argument("--baseline-only", action="store_true")
    args = p.parse_args(argv)
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"load average {load:.2f} at start, {os.cpu_count()} cores")
    baseline(args.device, args.baseline_size, args.baseline_omegas, args.baseline_repeat)
    if args.baseline_only:
        return 0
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
