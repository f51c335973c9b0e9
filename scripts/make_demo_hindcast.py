"""Write the SYNTHETIC demonstration hindcast data/demo/caspian_demo_hindcast.nc.

Reproducible: the same seed gives the same file. The climate parameters and
their sources are in oswec_ros/site/synthetic.py and docs/site.md; the data
are synthetic (a stand-in for the study's non-public SWAN hindcast), not
measurements or model output.

    python scripts/make_demo_hindcast.py [--out PATH] [--years 3] [--seed 2024]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from oswec_ros.config import REPO_ROOT, load_sites
from oswec_ros.site.synthetic import synthetic_hindcast, write_hindcast

DEFAULT_OUT = REPO_ROOT / "data" / "demo" / "caspian_demo_hindcast.nc"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=DEFAULT_OUT)
    p.add_argument("--sites", type=Path, default=REPO_ROOT / "config" / "sites.yaml")
    p.add_argument("--years", type=int, default=3)
    p.add_argument("--points-per-port", type=int, default=3)
    p.add_argument("--seed", type=int, default=2024)
    args = p.parse_args(argv)
    ds = synthetic_hindcast(load_sites(args.sites), years=args.years,
                            points_per_port=args.points_per_port, seed=args.seed)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_hindcast(ds, args.out)
    n = ds.sizes["point"] * ds.sizes["time"]
    print(f"wrote {args.out}: {n:,} SYNTHETIC records ({ds.sizes['point']} points x "
          f"{ds.sizes['time']} hours), {args.out.stat().st_size / 1e6:.2f} MB; "
          f"injected faults: {ds.attrs['injected_faults']}")


if __name__ == "__main__":
    main()
