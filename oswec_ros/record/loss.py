"""What a bag lacks of its run, topic by topic (no ROS).

A run of ``n`` steps publishes one message per step on each step topic: states 0..n on
/clock, /sea_state, /flap_state and /power, commands for steps 0..n-1 on /pto_command
(the final state needs no answer). :class:`LossLedger` notes each recorded message (its
log time gives its step) and its publisher's sequence number, and tells per topic

- ``missing``: steps of the run with no message: lost in transport, cut off by a recorder
  killed early (all n+1 when it died before its first chunk), or never published (a
  controller that was down, restarted, or a node that fell behind);
- ``restarts``: times the sequence numbers fell back (a restarted publisher: counting gaps
  in sequence numbers alone would miss what it never sent);
- ``sequence_gaps``: messages skipped in a publisher's sequence (the only measure for a
  topic without steps, /wave_spectrum).

Steps are counted against ``expected_steps`` (duration / dt of the run's provenance); without
it, only between the first and the last step recorded.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from .schema import base_topic

STEP_TOPICS = ("/clock", "/sea_state", "/flap_state", "/pto_command", "/power")
ANSWER_TOPICS = ("/pto_command",)  # one message per step but the last


@dataclass
class _Topic:
    steps: set = field(default_factory=set)
    sequence_gaps: int = 0
    restarts: int = 0
    last_seq: int | None = None


class LossLedger:
    """The messages of one run a bag holds, and what it lacks (see the module doc).

    ``dt`` [s]: the run's step; ``expected_steps`` [-]: its length n (None = unknown);
    ``topics``: the recorded topics.
    """

    def __init__(self, topics, dt: float, expected_steps: int | None):
        self.dt, self.expected_steps = dt, expected_steps
        self.topics = {t: _Topic() for t in topics}

    def note(self, topic: str, log_time: int, sequence: int | None = None) -> None:
        """One recorded message: ``log_time`` [ns] (its simulation stamp), publisher ``sequence``."""
        rec = self.topics[topic]
        if base_topic(topic) in STEP_TOPICS:
            rec.steps.add(int(round(log_time * 1e-9 / self.dt)))
        if sequence is None:
            return
        if rec.last_seq is not None and sequence <= rec.last_seq:
            rec.restarts += 1
        elif rec.last_seq is not None:
            rec.sequence_gaps += sequence - rec.last_seq - 1
        rec.last_seq = sequence

    def missing(self) -> dict[str, int]:
        """Step topic -> steps of the run with no message on it [-]."""
        out = {}
        for topic, rec in self.topics.items():
            if base_topic(topic) not in STEP_TOPICS:
                continue
            last = self.expected_steps if self.expected_steps is not None else max(rec.steps, default=-1)
            wanted = range(0, last) if base_topic(topic) in ANSWER_TOPICS else range(0, last + 1)
            out[topic] = sum(1 for k in wanted if k not in rec.steps)
        return out

    def lost(self) -> dict[str, int]:
        """Topic -> messages the bag lacks [-]: missing steps (step topics), sequence gaps (others)."""
        missing = self.missing()
        return {t: missing.get(t, rec.sequence_gaps) for t, rec in self.topics.items()}

    def restarts(self) -> dict[str, int]:
        return {t: rec.restarts for t, rec in self.topics.items()}

    @property
    def total_lost(self) -> int:
        return sum(self.lost().values())

    def metadata(self) -> dict[str, str]:
        """The custom_data items of metadata.yaml that report the loss."""
        return {"oswec_ros.lost_messages": str(self.total_lost),
                "oswec_ros.lost_by_topic": json.dumps({t: n for t, n in self.lost().items() if n}),
                "oswec_ros.publisher_restarts": json.dumps({t: n for t, n in self.restarts().items() if n}),
                "oswec_ros.expected_steps": str(self.expected_steps) if self.expected_steps is not None
                else "unknown"}

    def text(self) -> str:
        """What is lost, one line per topic ('' when nothing)."""
        restarts = self.restarts()
        lines = [f"  LOST {n} {t} message(s)" + (f" ({restarts[t]} publisher restart(s))" if restarts[t] else "")
                 for t, n in self.lost().items() if n or restarts[t]]
        return "\n".join(lines)


def expected_steps(provenance: dict) -> tuple[float | None, int | None]:
    """(dt [s], run length [steps]) from a bag's provenance, None where unknown."""
    def number(key):
        try:
            return float(provenance.get(key))
        except (TypeError, ValueError):
            return None
    dt, duration = number("dt"), number("duration")
    return dt, int(round(duration / dt)) if dt and duration else None


def recorded_topics(bag) -> list[str]:
    """The topics a bag was recording: its channels, and those its metadata.yaml lists (a recorder
    killed before its first chunk leaves no channel record, but the metadata of its start)."""
    topics = list(bag.topic_types())
    info = (bag.metadata or {}).get("rosbag2_bagfile_information", {})
    for entry in info.get("topics_with_message_count") or []:
        name = entry.get("topic_metadata", {}).get("name")
        if name and name not in topics:
            topics.append(name)
    return topics


def ledger_of(bag, topics=None) -> LossLedger:
    """The ledger of what a :class:`oswec_ros.record.Bag` holds (its provenance gives the run length);
    ``topics``: the topics it was recording (default :func:`recorded_topics`)."""
    dt, n = expected_steps(bag.provenance)
    ledger = LossLedger(topics or recorded_topics(bag), dt or 1.0, n)
    for m in bag.messages():
        ledger.note(m.topic, m.log_time, m.sequence)
    return ledger
