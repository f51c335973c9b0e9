"""Write a bag in the rosbag2 MCAP layout: ``<bag>/metadata.yaml`` + ``<bag>/<name>_0.mcap`` (no ROS).

The MCAP file is what ``ros2 bag record -s mcap`` writes: profile ``ros2``, one
schema per type (``ros2msg``), one channel per topic (CDR payloads, offered QoS
and type hash in the channel metadata), messages in zstd chunks. On top:

- **Crash safety.** :meth:`BagWriter.flush` closes the chunk in progress and
  hands it to the operating system; the recorder calls it every
  ``flush_period`` (0.5 s), so a killed recorder loses at most that much. Each
  flush also rewrites ``metadata.yaml`` (atomically) with the counts so far, so
  an unfinished bag still describes itself; :func:`oswec_ros.record.recover`
  finalises it.
- **Provenance** goes in an MCAP metadata record (:data:`PROVENANCE`) written
  before any message.
- **Times.** ``log_time`` is the message's own simulation stamp (every twin
  message starts with a ``std_msgs/Header``, whose first field is the stamp;
  /clock with its ``builtin_interfaces/Time``), so each message sits at its
  step; ``publish_time`` is the wall-clock time [ns] the recorder got it.
- **A live bag is locked.** The writer holds an advisory lock (``fcntl.flock``)
  on :data:`LOCK_NAME` in the bag folder from start to close; the kernel drops
  it when the recorder dies, however it dies. Recovery refuses a locked bag
  (:func:`bag_is_being_recorded`): it would rename a file still being written.
- **Sequence numbers** count the messages of each topic from 1 (unless given).
"""

from __future__ import annotations

import fcntl
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import yaml
from mcap.writer import CompressionType, Writer

from .schema import TopicInfo

PROVENANCE = "oswec_ros.provenance"   # MCAP metadata record with the run's provenance
ROSBAG2_VERSION = 9                   # metadata.yaml format of rosbag2 in Jazzy
CHUNK_SIZE = 1 << 20                  # [bytes] a chunk closes at this size, or at a flush
LOCK_NAME = "recording.lock"            # held by the recorder for the bag's lifetime
_CDR_LE = b"\x00\x01"


class _NoAliases(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    """Plain YAML (no &anchors): what rosbag2's own files look like. libyaml's emitter when
    PyYAML has it: 5x faster, and the recorder rewrites metadata.yaml at every flush."""

    def ignore_aliases(self, data) -> bool:
        return True


def dump_yaml(data) -> str:
    return yaml.dump(data, Dumper=_NoAliases, sort_keys=False)


class BagExistsError(FileExistsError):
    """The folder holds a bag already: runs are never overwritten."""


def stamp_ns(data: bytes, offset: int = 4) -> int:
    """The simulation stamp [ns] of a serialized twin message: its first field, a
    builtin_interfaces/Time (int32 sec, uint32 nanosec) right after the 4-byte CDR header
    (``offset`` 8 for a MarkerArray: its first marker's, after the array length)."""
    sec, nanosec = struct.unpack_from("<iI" if data[:2] == _CDR_LE else ">iI", data, offset)
    return sec * 1_000_000_000 + nanosec


def run_id_span(data: bytes) -> tuple[int, int]:
    """Where the ``run_id`` characters are in a serialized twin message: (start, end) byte indices.

    The layout every twin message shares: the 4-byte CDR header, ``header.stamp`` (8 bytes),
    ``header.frame_id`` (uint32 length with the NUL, then the characters), then ``run_id`` at the
    next 4-byte boundary (alignment counts from the end of the CDR header). ValueError when the
    payload is too short for that.
    """
    order = "<I" if data[:2] == _CDR_LE else ">I"
    try:
        (frame_len,) = struct.unpack_from(order, data, 12)
        pos = 4 + -(-(12 + frame_len) // 4) * 4
        (n,) = struct.unpack_from(order, data, pos)
    except struct.error:
        raise ValueError(f"a {len(data)}-byte payload has no run_id") from None
    start, end = pos + 4, pos + 4 + n - 1  # the length counts the NUL
    if n < 1 or end >= len(data):
        raise ValueError(f"a {len(data)}-byte payload has no run_id (length field {n})")
    return start, end


def run_id_of(data: bytes) -> str:
    """The ``run_id`` of a serialized twin message (no deserialization)."""
    start, end = run_id_span(data)
    return data[start:end].decode("utf-8", errors="replace")


def bag_is_being_recorded(bag_dir: Path) -> bool:
    """True while a recorder holds the bag folder's lock (it is alive and writing)."""
    path = Path(bag_dir) / LOCK_NAME
    try:
        f = open(path, "r")
    except FileNotFoundError:
        return False
    with f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def mcap_name(bag_dir: Path) -> str:
    return f"{bag_dir.name}_0.mcap"


@dataclass
class _TopicStats:
    info: TopicInfo
    channel_id: int
    count: int = 0


class BagWriter:
    """Writes one bag folder. ``with BagWriter(dir, topics, provenance) as bag: bag.write(...)``.

    ``topics``: the :class:`TopicInfo` of every topic to record; ``provenance``:
    string keys and values, stored before any message.
    """

    def __init__(self, bag_dir: str | Path, topics: Iterable[TopicInfo], provenance: dict | None = None,
                 chunk_size: int = CHUNK_SIZE):
        from .. import __version__

        self.bag_dir = Path(bag_dir)
        self.mcap_path = self.bag_dir / mcap_name(self.bag_dir)
        if (self.bag_dir / "metadata.yaml").exists() or self.mcap_path.exists():
            raise BagExistsError(f"{self.bag_dir} holds a bag already (choose another run name)")
        self.bag_dir.mkdir(parents=True, exist_ok=True)  # (a Rerun .rrd may be there first)
        self._lock = open(self.bag_dir / LOCK_NAME, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise BagExistsError(f"{self.bag_dir} is being recorded by another recorder") from None
        self._lock.write(f"{os.getpid()}\n")
        self._lock.flush()
        self._file = open(self.mcap_path, "wb")
        self._mcap = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library=f"oswec_ros {__version__} (mcap python)")
        self._topics: dict[str, _TopicStats] = {}
        schema_ids: dict[str, int] = {}
        for info in topics:
            if info.msgtype not in schema_ids:
                schema_ids[info.msgtype] = self._mcap.register_schema(
                    info.msgtype, "ros2msg", info.definition.encode())
            channel = self._mcap.register_channel(info.name, "cdr", schema_ids[info.msgtype], metadata={
                "offered_qos_profiles": dump_yaml([info.qos]), "topic_type_hash": info.type_hash})
            self._topics[info.name] = _TopicStats(info, channel)
        self._mcap.add_metadata(PROVENANCE, {k: str(v) for k, v in (provenance or {}).items()})
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False
        self.flush()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self._topics.values())

    def counts(self) -> dict[str, int]:
        return {name: t.count for name, t in self._topics.items()}

    def write(self, topic: str, data: bytes, *, log_time: int, publish_time: int | None = None,
              sequence: int | None = None) -> None:
        """One serialized (CDR) message; times [ns]; ``sequence`` None = its rank on the topic."""
        stats = self._topics[topic]
        stats.count += 1
        self._mcap.add_message(stats.channel_id, log_time=log_time, data=data,
                               publish_time=log_time if publish_time is None else publish_time,
                               sequence=sequence or stats.count)
        self.start_ns = log_time if self.start_ns is None else min(self.start_ns, log_time)
        self.end_ns = log_time if self.end_ns is None else max(self.end_ns, log_time)

    def flush(self) -> None:
        """Close the chunk in progress, hand the file to the OS and update metadata.yaml."""
        self._mcap.flush()
        self._write_metadata(complete=False)

    def close(self, extra: dict | None = None) -> None:
        """Finish the MCAP file (summary, indexes, footer) and write the final metadata.yaml;
        ``extra``: string items for its custom_data."""
        if self.closed:
            return
        self.closed = True
        metadata = self.metadata(complete=True, extra=extra)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_yaml(
            metadata["rosbag2_bagfile_information"])})
        self._mcap.finish()
        self._file.close()
        write_metadata_yaml(self.bag_dir, metadata)
        (self.bag_dir / LOCK_NAME).unlink(missing_ok=True)
        self._lock.close()  # releases the lock

    def metadata(self, complete: bool, extra: dict | None = None) -> dict:
        return bag_metadata(self.mcap_path.name, [(t.info, t.count) for t in self._topics.values()],
                            self.start_ns, self.end_ns, complete, extra)

    def _write_metadata(self, complete: bool) -> None:
        write_metadata_yaml(self.bag_dir, self.metadata(complete))


def bag_metadata(file_name: str, topics: list[tuple[TopicInfo, int]], start_ns: int | None,
                 end_ns: int | None, complete: bool, extra: dict | None = None) -> dict:
    """rosbag2's metadata.yaml content (version 9) for one MCAP file."""
    start = start_ns or 0
    duration = (end_ns - start_ns) if start_ns is not None else 0
    count = sum(n for _, n in topics)
    custom = {"oswec_ros.complete": str(complete).lower(), **(extra or {})}
    return {"rosbag2_bagfile_information": {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": info.name, "type": info.msgtype, "serialization_format": "cdr",
                                "offered_qos_profiles": [info.qos], "type_description_hash": info.type_hash},
             "message_count": n} for info, n in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": custom,
        "ros_distro": "jazzy",
    }}


def write_metadata_yaml(bag_dir: Path, metadata: dict) -> None:
    """Atomic: a reader (or a crash) never sees half a file."""
    tmp = bag_dir / "metadata.yaml.tmp"
    tmp.write_text(dump_yaml(metadata))
    os.replace(tmp, bag_dir / "metadata.yaml")
