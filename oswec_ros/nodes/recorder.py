"""recorder node: every twin topic, as serialized messages, into a bag (rosbag2 MCAP layout).

Subscribes raw (no deserialization) to ``/clock``, ``/wave_spectrum``
(transient-local, so it gets it even when started late), ``/sea_state``,
``/flap_state``, ``/pto_command`` and ``/power``, and writes
``<bags_dir>/<run_name>/`` with :class:`oswec_ros.record.BagWriter`: chunks
flushed every ``flush_period`` (a killed recorder loses at most that much),
the run's provenance (params file, device, git commit, seed, hydro database
hash, package versions) as MCAP metadata. Each message's log time is its own
simulation stamp, its publish time and sequence number the publisher's.

With ``stop_with_clock`` (what ``oswec twin`` sets) it stops by itself once the
run is over: ``/clock``'s publisher has gone and nothing came for
``idle_timeout``, so the last messages of the run are never cut off.
"""

from __future__ import annotations

import time
from pathlib import Path

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..config import ConfigError, read_yaml
from ..record import TWIN_TOPICS, BagExistsError, BagWriter, TopicInfo, stamp_ns
from ..record.provenance import run_provenance
from ..record.schema import LATCHED_TOPICS, message_class
from .base import LATCHED_QOS, BatchReader, Param, ParameterError, TwinNode, positive, run
from .params import DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, load_device_param, load_hydro_param, resolve_path

NAME = "recorder"

# flap_dynamics starts once every follower listens to one of these; a follower subscribes to them
# in this order, /clock last, so one seen on /clock is on both.
RUN_TOPICS = ("/flap_state", "/clock")
SETTLE = 0.3        # [s] after our subscriptions see their publishers, for the publishers to see them
# A follower's readers hold 10 000 messages per topic: a burst (a replay at --fast) waits there
# until it is taken. Reliable, like the twin's publishers (depth is no matching criterion).
FOLLOW_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

FOLLOW_PARAMS = (
    Param("stop_with_clock", False, "stop once /clock's publisher is gone and the topics are quiet"),
    Param("idle_timeout", 0.5, "quiet time before stopping with the clock [s]", positive, "> 0 [s]"),
    Param("match_timeout", 60.0, "wall time to wait for the publishers of the other topics [s]",
          positive, "> 0 [s]"),
)


class FollowsRun:
    """Mixin of nodes that follow a run (recorder, rerun bridge) without slowing it or missing any of it.

    Reading: a :class:`BatchReader`, taken every ``POLL_PERIOD`` (one callback per message
    slowed the lockstep twin by a further ~15 % on a 2-core machine).
    Start: the run topics (/clock, /flap_state) are subscribed to only once the other topics
    are connected to their publishers: flap_dynamics starts the run when it sees every
    follower on a run topic, and by then every message of the run has a matched reader.
    End: ``done`` is set once /clock had a publisher (or a step message came) and has none
    any more, and nothing came for ``idle_timeout``.
    Loss: a gap in a topic's publication sequence numbers is counted in ``lost``.
    """

    done = False
    started = False
    last_message = 0.0

    def follow(self, subscriptions: dict) -> None:
        """``subscriptions``: topic -> (message class, ``handler(msg, info)``, qos, raw)."""
        self._reader = BatchReader(self, self._poll)
        self._subs: list = []
        self._pending = {t: subscriptions[t] for t in RUN_TOPICS if t in subscriptions}
        for topic, args in subscriptions.items():
            if topic not in RUN_TOPICS:
                self._subscribe(topic, args)
        self._early = list(self._subs)
        self._follow_since, self._matched_at = time.monotonic(), None
        self.lost: dict[str, int] = dict.fromkeys(subscriptions, 0)
        self._last_seq: dict[str, int] = {}

    def _subscribe(self, topic: str, args: tuple) -> None:
        cls, handler, qos, raw = args
        self._subs.append((topic, self._reader.subscribe(cls, topic, qos, raw), handler))

    def _arm(self) -> None:
        now = time.monotonic()
        if all(sub.get_publisher_count() > 0 for _, sub, _ in self._early):
            self._matched_at = self._matched_at or now
        timed_out = now - self._follow_since > self.p["match_timeout"]
        if timed_out:
            self.get_logger().warning("no publisher yet on " + ", ".join(
                t for t, sub, _ in self._early if sub.get_publisher_count() == 0) + ": listening anyway")
        if timed_out or (self._matched_at is not None and now - self._matched_at > SETTLE):
            for topic, args in self._pending.items():
                self._subscribe(topic, args)
            self._pending = {}

    def _poll(self) -> None:
        if self._pending:
            self._arm()
        for topic, sub, handler in self._subs:
            taken = BatchReader.take(sub)
            for msg, info in taken:
                self._count_gap(topic, info["publication_sequence_number"])
                handler(msg, info)
            if taken:
                self.started = self.started or topic in RUN_TOPICS
                self.last_message = time.monotonic()
        self._check_end()

    def _count_gap(self, topic: str, seq: int) -> None:
        last = self._last_seq.get(topic)
        if last is not None and seq > last + 1:
            self.lost[topic] += seq - last - 1
        self._last_seq[topic] = seq  # (a lower number: another or a restarted publisher)

    def _check_end(self) -> None:
        clock_publishers = self.count_publishers("/clock")
        self.started = self.started or clock_publishers > 0
        if (self.p["stop_with_clock"] and self.started and clock_publishers == 0
                and time.monotonic() - self.last_message > self.p["idle_timeout"]):
            self.done = True

    def stop_following(self) -> None:
        self._reader.close()


def _twin_topics(v) -> bool:
    return len(v) > 0 and all(t in TWIN_TOPICS for t in v)


class RecorderNode(FollowsRun, TwinNode):
    """Records the twin's topics into <bags_dir>/<run_name>/ (rosbag2 layout, MCAP)."""

    PARAMS = (
        DEVICE_PARAM, DT_PARAM,
        Param("bag", "", "bag folder to write; empty = <bags_dir>/<run_name>"),
        Param("bags_dir", "bags", "folder of the bags"),
        Param("run_name", "", "run name; empty = run-<UTC date and time>"),
        Param("topics", list(TWIN_TOPICS), "topics to record", _twin_topics,
              "a non-empty list of twin topics (" + ", ".join(TWIN_TOPICS) + ")"),
        Param("flush_period", 0.5, "wall time between flushes [s]: what a killed recorder can lose",
              positive, "> 0 [s]"),
        Param("params_file", "", "the twin's params file, kept as provenance; empty = this node's"),
        HYDRO_CACHE_PARAM,
        *FOLLOW_PARAMS,
    )

    def __init__(self):
        super().__init__(NAME)
        name = self.p["run_name"] or time.strftime("run-%Y%m%d-%H%M%S", time.gmtime())
        bag_dir = Path(self.p["bag"]) if self.p["bag"] else Path(self.p["bags_dir"]) / name
        device_path = resolve_path(self.p["device"])
        device = load_device_param(self.p["device"])
        provenance = run_provenance(run_name=name, params=self._params(), device_text=device_path.read_text(),
                                    hydro=load_hydro_param(device, self.p["hydro_cache"]))
        try:
            self.bag = BagWriter(bag_dir, [TopicInfo.for_twin_topic(t) for t in self.p["topics"]], provenance)
        except BagExistsError as e:
            raise ParameterError(f"{NAME}: parameter 'bag'/'run_name': {e}") from None
        self.follow({topic: (message_class(TWIN_TOPICS[topic]), self._writer(topic),
                             LATCHED_QOS if topic in LATCHED_TOPICS else FOLLOW_QOS, True)
                     for topic in self.p["topics"]})
        self.create_timer(self.p["flush_period"], self.bag.flush)
        self.get_logger().info(f"recording {len(self.p['topics'])} topics to {bag_dir}")

    def _params(self) -> dict:
        if not self.p["params_file"]:
            return {"/**": {"ros__parameters": {"device": self.p["device"], "dt": self.p["dt"]}}}
        try:
            return read_yaml(self.p["params_file"])
        except ConfigError as e:
            raise ParameterError(f"{NAME}: parameter 'params_file': {e}") from None

    def _writer(self, topic: str):
        def write(data: bytes, info: dict) -> None:
            self.bag.write(topic, data, log_time=stamp_ns(data), publish_time=info["source_timestamp"],
                           sequence=info["publication_sequence_number"])
        return write

    def finish(self) -> None:
        self.stop_following()
        lost = {t: n for t, n in self.lost.items() if n}
        self.bag.close(extra={"oswec_ros.lost_messages": str(sum(lost.values()))})
        counts = ", ".join(f"{t} {n}" for t, n in self.bag.counts().items())
        self.get_logger().info(f"recorded {self.bag.message_count} messages to {self.bag.bag_dir}: {counts}")
        if lost:
            self.get_logger().error(f"LOST messages (gaps in the publishers' sequence numbers): {lost}")


NODE_CLASS = RecorderNode


def main(args=None) -> int:
    return run(NAME, RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
