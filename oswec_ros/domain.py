"""A ROS_DOMAIN_ID that no other twin run on this machine is using (no ROS imports).

LOCALHOST discovery keeps DDS traffic on this machine, but two runs on the
same machine and domain still see each other's topics. Each launcher (and
each test session) therefore holds an advisory lock on one domain id for as
long as it runs (``<tmp>/oswec-ros-domains/<id>.lock``, which records the
holder's pid); the next one takes the next free id. The lock goes away with
the process, also when it is killed.

A domain given explicitly (``--domain-id``, or ``ROS_DOMAIN_ID`` in the environment) is locked
too (:func:`hold_domain_id`): a domain another twin holds is refused. The one hand-over: a holder
that starts launchers as its children (a test session running ``oswec twin`` in a subprocess, so
that the test can listen to the run) exports :data:`HOLDER_ENV` = its pid with the domain
(:func:`hand_down`); a process whose ancestor is that pid, and whose lock file records it, may use
the domain without holding the lock. The holder then answers for running one child twin at a time.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

DOMAIN_IDS = range(1, 101)  # ROS 2 domain ids that map to valid DDS ports on Linux
LOCK_DIR = Path(tempfile.gettempdir()) / "oswec-ros-domains"
HOLDER_ENV = "OSWEC_ROS_DOMAIN_HOLDER"  # pid of the process that holds ROS_DOMAIN_ID for its children
_held: dict[int, object] = {}  # id -> open lock file, kept for the life of the process


class DomainError(RuntimeError):
    """No domain could be reserved, or the one asked for is another run's."""


def _try_lock(domain: int) -> bool:
    """Lock ``domain`` for this process (True), or False if another process holds it."""
    if domain in _held:
        return True
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    # not "w": opening must not truncate the pid that the current holder recorded
    f = open(LOCK_DIR / f"{domain}.lock", "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.close()
        return False
    f.truncate(0)
    f.write(str(os.getpid()))
    f.flush()
    _held[domain] = f
    return True


def reserve_domain_id(start: int | None = None) -> int:
    """Lock and return a free domain id, trying ``start`` first (default: one picked by pid)."""
    first = (os.getpid() if start is None else start - DOMAIN_IDS.start) % len(DOMAIN_IDS)
    for i in range(len(DOMAIN_IDS)):
        domain = DOMAIN_IDS[(first + i) % len(DOMAIN_IDS)]
        if _try_lock(domain):
            return domain
    raise DomainError(f"no free ROS_DOMAIN_ID in {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1}: "
                      f"{len(DOMAIN_IDS)} twin runs at once on this machine?")


def holder_pid(domain: int) -> int | None:
    """The pid recorded in ``domain``'s lock file (None: no or no readable record)."""
    try:
        return int((LOCK_DIR / f"{domain}.lock").read_text().strip())
    except (OSError, ValueError):
        return None


def _ancestors(pid: int) -> set[int]:
    """The parent, grandparent, ... of ``pid`` (from /proc)."""
    found = set()
    while pid > 1:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            break
        pid = int(stat.rsplit(")", 1)[1].split()[1])  # the field after the state: ppid
        found.add(pid)
    return found


def handed_down(domain: int, env=os.environ) -> bool:
    """True if an ancestor of this process holds ``domain`` and handed it down (:data:`HOLDER_ENV`)."""
    holder = holder_pid(domain)
    return holder is not None and env.get(HOLDER_ENV) == str(holder) and holder in _ancestors(os.getpid())


def hold_domain_id(domain: int, source: str = "--domain-id", env=os.environ) -> int:
    """Lock exactly ``domain`` (or use it as handed down by an ancestor); DomainError if another
    twin run holds it. ``source`` names where the id came from, for the message."""
    if domain not in DOMAIN_IDS:
        raise DomainError(f"{source} {domain}: expected a ROS_DOMAIN_ID in {DOMAIN_IDS.start}-{DOMAIN_IDS.stop - 1}")
    if _try_lock(domain) or handed_down(domain, env):
        return domain
    raise DomainError(f"ROS_DOMAIN_ID {domain} ({source}) is held by another twin run (pid {holder_pid(domain)}): "
                      "its topics would mix with this run's; choose another --domain-id or unset ROS_DOMAIN_ID")


def hand_down(env) -> int:
    """Reserve a domain for this process and export it in ``env`` to the launchers it starts."""
    domain = reserve_domain_id()
    env["ROS_DOMAIN_ID"] = str(domain)
    env[HOLDER_ENV] = str(os.getpid())
    return domain
