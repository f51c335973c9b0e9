"""Write the hydro databases of the shipped device files into oswec_ros/hydro/shipped/.

    .venv/bin/python scripts/ship_hydro.py [--cache DIR]
    .venv/bin/python scripts/ship_hydro.py --rederive

Run it after changing a device file in config/devices/ (tests/test_hydro_shipped.py fails until
then). An entry already in the user's cache (``--cache``, default the usual one) is copied, so
only a changed device costs a BEM run; databases of devices that no longer exist are removed.

``--rederive``: after a change of what the database derives from the BEM results (impulse
responses, natural period, state-space fit; tests/test_hydro_shipped.py says when), rewrite each
shipped HDF5 file from its own NetCDF (the BEM dataset): no BEM run, the same cache keys.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from oswec_ros.config import CONFIG_DIR, load_device
from oswec_ros.hydro import get_hydro
from oswec_ros.hydro.bemio import read_netcdf, write_bemio_h5
from oswec_ros.hydro.database import SHIPPED_DIR, cache_paths


def rederive() -> int:
    """Rewrite every shipped HDF5 file from its NetCDF with today's derivation."""
    for nc in sorted(SHIPPED_DIR.glob("*.nc")):
        h, ds = read_netcdf(nc)
        tmp = nc.with_suffix(".h5.tmp")
        write_bemio_h5(tmp, ds, h)
        tmp.replace(nc.with_suffix(".h5"))
        print(f"{nc.with_suffix('.h5').name}: rederived (T_n {h.natural_period:.3f} s)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, default=None, help="hydro cache to take entries from")
    parser.add_argument("--rederive", action="store_true", help="rewrite the HDF5 files from their NetCDF (no BEM)")
    args = parser.parse_args(argv)
    if args.rederive:
        return rederive()
    SHIPPED_DIR.mkdir(exist_ok=True)
    keep = set()
    for path in sorted((CONFIG_DIR / "devices").glob("*.yaml")):
        device = load_device(path)
        t0 = time.perf_counter()
        h = get_hydro(device, cache_dir=args.cache)  # the cache, or a BEM run into it
        _, h5, nc = cache_paths(device, SHIPPED_DIR)
        for src, dst in ((Path(h.meta["path"]), h5), (Path(h.meta["netcdf_path"]), nc)):
            if src.resolve() != dst.resolve():
                shutil.copyfile(src, dst)
        keep |= {h5.name, nc.name}
        print(f"{path.name}: {h5.name} ({h.meta['source']}, {h.meta.get('nb_panels')} panels, "
              f"{time.perf_counter() - t0:.1f} s)")
    for stale in sorted(p for p in SHIPPED_DIR.iterdir() if p.name not in keep):
        stale.unlink()
        print(f"removed {stale.name} (no device file has its key)")
    print(f"{len(keep) // 2} databases in {SHIPPED_DIR}, {sum((SHIPPED_DIR / n).stat().st_size for n in keep) / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
