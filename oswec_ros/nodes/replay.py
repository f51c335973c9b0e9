"""Republish a recorded bag over ROS 2, with /clock: the ROS 2 side of ``oswec replay``.

The bag is read by :mod:`oswec_ros.record` (pure MCAP); this module only publishes.

Messages go out in log-time (simulation-time) order as recorded (the CDR bytes
unchanged), each topic with its recorded QoS (``/wave_spectrum``
transient-local). ``rate`` 1.0 plays simulation time in real time, 2.0 twice
as fast; ``rate=None`` (``--fast``) as fast as the middleware takes them.
``/clock`` is republished as recorded; when it is not replayed (not recorded,
or left out of ``topics``) one is made at each new message time, so nodes with
``use_sim_time`` follow the replay either way. Messages of another run than the
bag's (its first /wave_spectrum's ``run_id``; a bag recorded before the filter)
are not replayed, and counted (``ReplayStats.foreign``).
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Iterator

import rclpy
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from ..progress import Progress, report
from ..record import Bag, BagError, run_id_of
from ..rosenv import apply_defaults
from ..record.schema import base_topic
from .base import message_class, not_yet_listening, wait_for_acks

WAIT_TIMEOUT = 30.0  # [s] for the nodes of ``wait_for``


@dataclass
class ReplayStats:
    """What a replay sent."""

    messages: int = 0
    counts: dict = field(default_factory=dict)   # topic -> messages
    wall_time: float = 0.0                        # [s]
    sim_start: float = 0.0                        # [s]
    sim_end: float = 0.0                          # [s]
    interrupted: bool = False
    foreign: dict = field(default_factory=dict)   # topic -> messages of another run, not replayed

    @property
    def rate(self) -> float:
        """Messages per second of wall time."""
        return self.messages / self.wall_time if self.wall_time > 0 else float("nan")

    def text(self) -> str:
        how = "INTERRUPTED after" if self.interrupted else "replayed"
        return (f"{how} {self.messages} messages (sim time {self.sim_start:.1f}-{self.sim_end:.1f} s) in "
                f"{self.wall_time:.2f} s wall ({self.rate:.0f} messages/s): "
                + ", ".join(f"{t} {n}" for t, n in self.counts.items())
                + (f"; skipped {sum(self.foreign.values())} messages of another run: {self.foreign}"
                   if self.foreign else ""))


def _qos(channel_metadata: dict) -> QoSProfile:
    """The recorded offered QoS of a channel (reliable keep-last; transient-local if latched)."""
    import yaml
    profile = (yaml.safe_load(channel_metadata.get("offered_qos_profiles", "") or "[]") or [{}])[0]
    latched = profile.get("durability") == "transient_local"
    return QoSProfile(depth=int(profile.get("depth", 1000)), history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class Player:
    """A node that republishes a bag; ``play()`` returns :class:`ReplayStats`."""

    def __init__(self, bag: Bag, *, topics=None, node_name: str = "replay"):
        self.bag = bag
        types = bag.topic_types()
        unknown = sorted(set(topics or ()) - set(types))
        if unknown:
            raise BagError(f"{bag.path}: no topic {', '.join(unknown)} in the bag; it has {', '.join(types)}")
        self.topics = list(topics) if topics else list(types)
        self.node = rclpy.create_node(node_name)
        metadata = {c.topic: dict(c.metadata) for c in bag.channels.values()}
        self.publishers = {t: self.node.create_publisher(message_class(types[t]), t, _qos(metadata[t]))
                           for t in self.topics}
        self.clock_pub = None if "/clock" in self.publishers else self.node.create_publisher(
            Clock, "/clock", _qos(metadata.get("/clock", {})))
        first = next(bag.messages(["/wave_spectrum"]), None) if "/wave_spectrum" in types else None
        self.run_id = _run_id(first.data) if first is not None else None
        # the twin's own messages carry the run id; the standard ones (/joint_states ...) do not
        self.with_run_id = {t for t in self.topics if types[t].startswith("oswec_interfaces/")}

    def wait_for(self, nodes, timeout: float = WAIT_TIMEOUT) -> None:
        """Block until every node in ``nodes`` listens, as flap_dynamics waits for its followers
        (:func:`oswec_ros.nodes.base.not_yet_listening`)."""
        run_topics = {"/clock": self.clock_pub or self.publishers["/clock"]}
        states = [t for t in self.publishers if base_topic(t) == "/flap_state"]  # an array's: flap 1's
        if states:
            run_topics[states[0]] = self.publishers[states[0]]
        deadline = time.monotonic() + timeout
        while missing := not_yet_listening(self.node, run_topics, nodes):
            if time.monotonic() > deadline:
                raise TimeoutError(f"replay: still waiting after {timeout} s for {', '.join(missing)}")
            time.sleep(0.05)

    def play(self, rate: float | None = 1.0, progress: Progress | None = None, observer=None) -> ReplayStats:
        """Publish every message; ``rate`` None = as fast as possible. ``observer(raw)`` sees each
        message once published; ``progress`` (:mod:`oswec_ros.progress`) hears of every 1000th.
        Ctrl-C stops it (``interrupted``)."""
        stats = ReplayStats(counts=dict.fromkeys(self.topics, 0))
        counts = self.bag.message_counts()
        total = sum(counts[t] for t in self.topics)
        report(progress, 0, total, "replay")
        wall0, sim0, last_clock = time.perf_counter(), None, None
        try:
            for m in self.bag.messages(self.topics):
                if self.run_id is not None and m.topic in self.with_run_id and _run_id(m.data) not in (None, self.run_id):
                    stats.foreign[m.topic] = stats.foreign.get(m.topic, 0) + 1
                    continue
                sim0 = m.log_time if sim0 is None else sim0
                if rate is not None:
                    _sleep_until(wall0 + (m.log_time - sim0) * 1e-9 / rate)
                if self.clock_pub is not None and m.log_time != last_clock:
                    self.clock_pub.publish(_clock(m.log_time))
                    last_clock = m.log_time
                self.publishers[m.topic].publish(m.data)
                if observer is not None:
                    observer(m)
                stats.counts[m.topic] += 1
                stats.messages += 1
                stats.sim_end = m.log_time * 1e-9
                if stats.messages % 1000 == 0:
                    report(progress, stats.messages, total, "replay")
        except KeyboardInterrupt:
            stats.interrupted = True
        stats.sim_start = (sim0 or 0) * 1e-9
        stats.wall_time = time.perf_counter() - wall0
        if rclpy.ok():  # (Ctrl-C shuts the context down)
            wait_for_acks(self.publishers.values())
        return stats

    def destroy(self) -> None:
        self.node.destroy_node()


def _run_id(data: bytes) -> str | None:
    """The run id of a twin message; None for one without (/clock)."""
    try:
        return run_id_of(data)
    except ValueError:
        return None


def _clock(ns: int) -> bytes:
    return serialize_message(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))


def _sleep_until(t: float) -> None:
    delay = t - time.perf_counter()
    if delay > 0:
        time.sleep(delay)


@contextmanager
def open_player(bag: Bag, *, topics=None) -> Iterator[Player]:
    """ROS 2 initialised (discovery on this machine unless set otherwise), a :class:`Player` of
    ``bag``; the player destroyed and ROS 2 shut down on the way out."""
    apply_defaults()
    rclpy.init()
    player = None
    try:
        player = Player(bag, topics=topics)
        yield player
    finally:
        if player is not None:
            player.destroy()
        rclpy.try_shutdown()


def replay(bag: Bag, *, rate: float | None = 1.0, topics=None, wait_for=(), progress=None) -> ReplayStats:
    """Init ROS 2, republish ``bag``, shut down (see :class:`Player`)."""
    with open_player(bag, topics=topics) as player:
        if wait_for:
            player.wait_for(wait_for)
        return player.play(rate, progress)
