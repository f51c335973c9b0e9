"""A ROS_DOMAIN_ID that no other twin run on this machine is using (no ROS imports).

LOCALHOST discovery keeps DDS traffic on this machine, but two runs on the
same machine and domain still see each other's topics. Each launcher (and
each test session) therefore holds an advisory lock on one domain id for as
long as it runs; the next one takes the next free id. The lock goes away with
the process, also when it is killed.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

DOMAIN_IDS = range(1, 101)  # ROS 2 domain ids that map to valid DDS ports on Linux
LOCK_DIR = Path(tempfile.gettempdir()) / "oswec-ros-domains"
_held: dict[int, object] = {}  # id -> open lock file, kept for the life of the process


def reserve_domain_id(start: int | None = None) -> int:
    """Lock and return a free domain id, trying ``start`` first (default: one picked by pid)."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    first = (os.getpid() if start is None else start - DOMAIN_IDS.start) % len(DOMAIN_IDS)
    for i in range(len(DOMAIN_IDS)):
        domain = DOMAIN_IDS[(first + i) % len(DOMAIN_IDS)]
        if domain in _held:
            return domain
        f = open(LOCK_DIR / f"{domain}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        _held[domain] = f
        return domain
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1}: "
                       f"{len(DOMAIN_IDS)} twin runs at once on this machine?")
