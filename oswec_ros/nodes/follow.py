"""How a node follows a run (recorder, Rerun bridge) without slowing it or missing any of it.

:class:`FollowsRun` is the mixin; ``FOLLOW_PARAMS`` its parameters and ``FOLLOW_QOS`` the QoS of
its readers. flap_dynamics starts a run once every follower listens (:data:`RUN_TOPICS`).
"""

from __future__ import annotations

import time

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..record.schema import base_topic
from .base import BatchReader, Param, positive

# flap_dynamics starts once every follower listens to one of these; a follower subscribes to them
# in this order, /clock last, so one seen on /clock is on both.
RUN_TOPICS = ("/flap_state", "/clock")
SETTLE = 0.3        # [s] after our subscriptions see their publishers, for the publishers to see them
# A follower's readers hold 10 000 messages per topic: a burst (a replay at --fast) waits there
# until it is taken. Reliable, like the twin's publishers (depth is no matching criterion).
FOLLOW_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

FOLLOW_PARAMS = (
    Param("stop_with_clock", False, "stop once /clock's publisher is gone and the topics are quiet"),
    Param("idle_timeout", 2.0, "quiet time before stopping with the clock [s] (the slowest node, e.g. sea_state starved on a loaded machine, may still be sending)", positive, "> 0 [s]"),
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
    Runs: a handler returns False for a message it did not take (another run's, an invalid
    one); only the ones taken count for the gaps and the end of the run.
    """

    done = False
    started = False
    last_message = 0.0

    def follow(self, subscriptions: dict) -> None:
        """``subscriptions``: topic -> (message class, ``handler(msg, info)``, qos, raw)."""
        self._reader = BatchReader(self, self._poll)
        self._subs: list = []
        # an array's flap states too (/flap_N/flap_state), /clock last
        run_topics = sorted((t for t in subscriptions if base_topic(t) in RUN_TOPICS), key=lambda t: t == "/clock")
        self._pending = {t: subscriptions[t] for t in run_topics}
        for topic, args in subscriptions.items():
            if topic not in self._pending:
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
            taken = [(msg, info) for msg, info in taken if handler(msg, info)]
            for _, info in taken:
                self._count_gap(topic, info["publication_sequence_number"])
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
