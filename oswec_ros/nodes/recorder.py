"""recorder node: every twin topic, as serialized messages, into a bag (rosbag2 MCAP layout).

Subscribes raw (no deserialization) to ``/clock``, ``/wave_spectrum``
(transient-local, so it gets it even when started late), ``/sea_state``,
``/flap_state``, ``/pto_command`` and ``/power``, and writes
``<bags_dir>/<run_name>/`` with :class:`oswec_ros.record.BagWriter`: chunks
flushed every ``flush_period`` (a killed recorder loses at most that much),
the run's provenance (params file, device, git commit, seed, hydro database
hash, package versions) as MCAP metadata. Each message's log time is its own
simulation stamp, its publish time and sequence number the publisher's.

Only the run's messages are written (``run_id``, read from the payload without
deserializing it; by hand, the first message's run): the others are counted in
``metadata.yaml`` (``oswec_ros.foreign_messages``). ``/clock`` cannot say whose
it is, so the bag's ``/clock`` is made from the run's flap states (the very
bytes flap_dynamics publishes: the same stamp). What the bag lacks of the run,
per topic, is counted by :class:`oswec_ros.record.loss.LossLedger` and written
in ``metadata.yaml`` (``oswec_ros.lost_messages``, ``lost_by_topic``,
``publisher_restarts``; ``complete`` is false when anything is lost).

With ``stop_with_clock`` (what ``oswec twin`` sets) it stops by itself once the
run is over: ``/clock``'s publisher has gone and nothing came for
``idle_timeout``, so the last messages of the run are never cut off.
"""

from __future__ import annotations

import json
import struct
import time
from pathlib import Path

from ..config import ConfigError, read_yaml
from ..messages import RunGate
from ..record import TWIN_TOPICS, BagExistsError, BagWriter, TopicInfo, run_id_of, stamp_ns
from ..record.loss import LossLedger, expected_steps
from ..record.provenance import run_provenance
from ..record.schema import LATCHED_TOPICS, STANDARD_TOPICS, expand_topics, flap_topic, is_twin_topic, topic_type
from .base import LATCHED_READER_QOS, Param, ParameterError, TwinNode, message_class, positive, run
from .follow import FOLLOW_PARAMS, FOLLOW_QOS, FollowsRun
from .params import (ARRAY_PARAM, DEVICE_PARAM, DT_PARAM, HYDRO_CACHE_PARAM, RUN_ID_PARAM, load_array_hydro_param,
                     load_array_param, load_device_param, load_hydro_param, resolve_path)

NAME = "recorder"
CLOCK_BYTES = 12  # a serialized Clock: the CDR header and one builtin_interfaces/Time


def _twin_topics(v) -> bool:
    return len(v) > 0 and all(is_twin_topic(t) for t in v)


class RecorderNode(FollowsRun, TwinNode):
    """Records the twin's topics into <bags_dir>/<run_name>/ (rosbag2 layout, MCAP)."""

    PARAMS = (
        DEVICE_PARAM, ARRAY_PARAM, DT_PARAM, RUN_ID_PARAM,
        Param("bag", "", "bag folder to write; empty = <bags_dir>/<run_name>"),
        Param("bags_dir", "bags", "folder of the bags"),
        Param("run_name", "", "run name; empty = run-<UTC date and time>"),
        Param("topics", [t for t in TWIN_TOPICS if t not in STANDARD_TOPICS], "topics to record (in an array, "
              "/flap_state, /pto_command and /power stand for every flap's)", _twin_topics,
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
        array = load_array_param(self.p["array"])
        hydro = (load_array_hydro_param(array, self.p["hydro_cache"]) if array
                 else load_hydro_param(load_device_param(self.p["device"]), self.p["hydro_cache"]))
        provenance = run_provenance(run_name=name, params=self._params(), device_text=device_path.read_text(),
                                    hydro=hydro, array_text=Path(array.source).read_text() if array else "")
        self.topics = expand_topics(self.p["topics"], array.n_flaps if array else None)
        self.clock_source = flap_topic("/flap_state", 1 if array else None)  # /clock from its stamps
        try:
            self.bag = BagWriter(bag_dir, [TopicInfo.for_twin_topic(t) for t in self.topics], provenance)
        except BagExistsError as e:
            raise ParameterError(f"{NAME}: parameter 'bag'/'run_name': {e}") from None
        self.gate = RunGate(self.p["run_id"])
        self.ledger = LossLedger(self.topics, self.p["dt"], expected_steps(provenance)[1])
        self.follow({topic: (message_class(topic_type(topic)), self._writer(topic),
                             LATCHED_READER_QOS if topic in LATCHED_TOPICS else FOLLOW_QOS, True)
                     for topic in self.topics})
        self.create_timer(self.p["flush_period"], self.bag.flush)
        self.get_logger().info(f"recording {len(self.topics)} topics to {bag_dir}")

    def _params(self) -> dict:
        if not self.p["params_file"]:
            return {"/**": {"ros__parameters": {"device": self.p["device"], "dt": self.p["dt"]}}}
        try:
            return read_yaml(self.p["params_file"])
        except ConfigError as e:
            raise ParameterError(f"{NAME}: parameter 'params_file': {e}") from None

    def _writer(self, topic: str):
        def write(data: bytes, info: dict) -> bool:
            if topic == "/clock":
                return False  # whose? unknown: written from the run's flap states instead
            if topic in STANDARD_TOPICS:  # no run id: standard_topics sends only its run's steps
                return self._write_standard(topic, data, info)
            try:
                run_id, log_time = run_id_of(data), stamp_ns(data)
            except (ValueError, struct.error):
                self.gate.reject(topic)
                return False
            if not self.gate.admit(topic, run_id):
                return False
            self._write(topic, data, log_time, info)
            if topic == self.clock_source and "/clock" in self.topics:
                self._write("/clock", data[:CLOCK_BYTES], log_time, info)
            return True
        return write

    def _write_standard(self, topic: str, data: bytes, info: dict) -> bool:
        try:
            log_time = stamp_ns(data, 8 if topic == "/markers" else 4)
        except struct.error:
            self.gate.reject(topic)
            return False
        self._write(topic, data, log_time, info)
        return True

    def _write(self, topic: str, data: bytes, log_time: int, info: dict) -> None:
        sequence = info["publication_sequence_number"]
        self.bag.write(topic, data, log_time=log_time, publish_time=info["source_timestamp"], sequence=sequence)
        self.ledger.note(topic, log_time, sequence)

    def finish(self) -> None:
        self.stop_following()
        extra = {**self.ledger.metadata(), "oswec_ros.run_id": self.gate.run_id,
                 "oswec_ros.foreign_messages": json.dumps(self.gate.foreign),
                 "oswec_ros.invalid_messages": json.dumps(self.gate.invalid)}
        if self.ledger.total_lost:
            extra["oswec_ros.complete"] = "false"
        self.bag.close(extra=extra)
        counts = ", ".join(f"{t} {n}" for t, n in self.bag.counts().items())
        self.get_logger().info(f"recorded {self.bag.message_count} messages to {self.bag.bag_dir}: {counts}")
        if self.ledger.total_lost:
            self.get_logger().error("the bag lacks messages of the run:\n" + self.ledger.text())
        if self.gate.text():
            self.get_logger().warning(self.gate.text())


NODE_CLASS = RecorderNode


def main(args=None) -> int:
    return run(NAME, RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
