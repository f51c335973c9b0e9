"""Read a recorded bag (rosbag2 MCAP layout), finished or not (no ROS).

A finished MCAP file is read through its index, in log-time order. An
unfinished one (the recorder was killed) is read record by record up to the
last complete record; everything in its complete chunks is there, and
:func:`oswec_ros.record.recover` turns it into a finished file.
Messages are decoded with the schemas stored in the file (mcap_ros2), so a bag
needs nothing installed to be read.
"""

from __future__ import annotations

import io
import json
import struct
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Iterator, NamedTuple

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from zstandard import ZstdError

from .bag import PROVENANCE

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = 9  # opcode (1 byte) + length (8 bytes)
_CORRUPT = (McapError, ValueError, struct.error, ZstdError)  # what a torn record raises


class BagError(ValueError):
    """Not a readable bag (the message names the file and what is wrong)."""


class RawMessage(NamedTuple):
    topic: str
    log_time: int       # [ns] simulation time of the message
    publish_time: int   # [ns] wall-clock send time
    sequence: int
    data: bytes         # CDR


@dataclass
class Records:
    """The complete top-level records of an MCAP file, read in file order."""

    records: list
    valid_bytes: int     # the file is intact up to here
    size: int            # file size [bytes]
    finished: bool       # has its footer

    @property
    def chunks(self) -> int:
        return sum(isinstance(r, Chunk) for r in self.records)


def _parse_one(blob: bytes):
    """The one record in ``blob`` (None for a record type the reader skips)."""
    return next(iter(StreamReader(io.BytesIO(blob), skip_magic=True, emit_chunks=True).records), None)


def scan_records(path: Path) -> Records:
    """Every complete record of ``path``; stops at the first truncated or corrupt one
    (a chunk whose CRC does not match counts as corrupt)."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        raise BagError(f"{path}: not an MCAP file (bad magic)")
    pos, records, finished = MAGIC_SIZE, [], False
    while pos + _RECORD_HEAD <= len(data):
        length = int.from_bytes(data[pos + 1:pos + _RECORD_HEAD], "little")
        end = pos + _RECORD_HEAD + length
        if end > len(data):
            break
        try:
            record = _parse_one(data[pos:end])
            if isinstance(record, Chunk):
                breakup_chunk(record, validate_crc=True)
        except _CORRUPT:
            break
        records.append(record)
        pos = end
        if isinstance(record, Footer):
            finished = data[pos:pos + MAGIC_SIZE] == MAGIC
            pos += MAGIC_SIZE
            break
    return Records(records, pos, len(data), finished)


def _plain_name(name) -> bool:
    """A bare file name: no folder part, not '.' or '..' (a bag never points outside itself)."""
    return isinstance(name, str) and name not in ("", ".", "..") and Path(name).name == name \
        and "\\" not in name


def _is_finished(path: Path) -> bool:
    with open(path, "rb") as f:
        f.seek(0, io.SEEK_END)
        if f.tell() < 2 * MAGIC_SIZE:
            return False
        f.seek(-MAGIC_SIZE, io.SEEK_END)
        return f.read(MAGIC_SIZE) == MAGIC


class Bag:
    """A recorded run: ``Bag("bags/run1")`` (the folder) or the ``.mcap`` file itself.

    A finished file's chunks are checked against their CRCs when the bag is opened: a damaged
    chunk raises :class:`BagError` naming the chunk and its topics (``verify=False`` reads
    the file anyway, as it is). An unfinished file is read up to its first damaged record.
    """

    def __init__(self, path: str | Path, *, verify: bool = True):
        self.path = Path(path)
        if self.path.is_dir():
            self.metadata = self._read_metadata(self.path / "metadata.yaml")
            files = self.metadata["rosbag2_bagfile_information"].get("relative_file_paths") or []
            if len(files) != 1:
                raise BagError(f"{self.path}/metadata.yaml: expected one file in relative_file_paths, "
                               f"got {files!r}")
            if not _plain_name(files[0]):
                raise BagError(f"{self.path}/metadata.yaml: relative_file_paths entry {files[0]!r} is not "
                               f"a file name inside the bag folder")
            self.mcap_path = self.path / files[0]
        elif self.path.is_file():
            self.metadata, self.mcap_path = None, self.path
        else:
            raise BagError(f"{self.path}: no such bag (a bag folder with metadata.yaml, or an .mcap file)")
        if not self.mcap_path.is_file():
            raise BagError(f"{self.mcap_path}: the bag's MCAP file is missing")
        self.finished = _is_finished(self.mcap_path)
        self._decoders = DecoderFactory()
        if verify and self.finished:
            self.verify()

    def verify(self) -> None:
        """Raise :class:`BagError` if a chunk of the finished file does not match its CRC
        (or cannot be read); the message names the chunk, its time span and its topics."""
        summary = self._summary()
        with open(self.mcap_path, "rb") as f:
            for i, index in enumerate(summary.chunk_indexes):
                f.seek(index.chunk_start_offset)
                try:
                    chunk = _parse_one(f.read(index.chunk_length))
                    breakup_chunk(chunk, validate_crc=True)
                except _CORRUPT as e:
                    topics = sorted({summary.channels[c].topic for c in index.message_index_offsets
                                     if c in summary.channels})
                    raise BagError(
                        f"{self.mcap_path}: chunk {i + 1} of {len(summary.chunk_indexes)} (at byte "
                        f"{index.chunk_start_offset}, log time {index.message_start_time * 1e-9:.1f}-"
                        f"{index.message_end_time * 1e-9:.1f} s, topics {', '.join(topics)}) is damaged "
                        f"({e}); read it anyway with verify=False (oswec replay --no-verify)") from None

    @staticmethod
    def _read_metadata(path: Path) -> dict:
        try:
            data = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise BagError(f"{path}: missing (not a rosbag2 folder)") from None
        except yaml.YAMLError as e:
            raise BagError(f"{path}: not valid YAML: {e}") from None
        if not isinstance(data, dict) or "rosbag2_bagfile_information" not in data:
            raise BagError(f"{path}: no 'rosbag2_bagfile_information' section")
        return data

    @property
    def custom_data(self) -> dict:
        """metadata.yaml's custom_data (completeness, losses, foreign messages, run id); {} without one."""
        if self.metadata is None:
            return {}
        return self.metadata["rosbag2_bagfile_information"].get("custom_data") or {}

    @property
    def name(self) -> str:
        return self.mcap_path.parent.name if self.metadata is not None else self.mcap_path.stem

    # ------------------------------------------------------------ contents
    @cached_property
    def _scan(self) -> Records:
        return scan_records(self.mcap_path)

    @cached_property
    def _linear(self) -> tuple[dict, dict, list]:
        """Schemas, channels, metadata and messages of an unfinished file, in file order."""
        schemas, channels, metadata, messages = {}, {}, [], []
        for record in self._scan.records:
            inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
            for r in inner:
                if isinstance(r, Schema):
                    schemas[r.id] = r
                elif isinstance(r, Channel):
                    channels[r.id] = r
                elif isinstance(r, Message):
                    messages.append(r)
                elif isinstance(r, Metadata):
                    metadata.append(r)
        return schemas, channels, metadata, messages

    def _summary(self):
        try:
            with open(self.mcap_path, "rb") as f:
                summary = make_reader(f).get_summary()
        except _CORRUPT as e:
            raise BagError(f"{self.mcap_path}: damaged summary section ({e})") from None
        if summary is None:
            raise BagError(f"{self.mcap_path}: finished MCAP file without a summary section")
        return summary

    @cached_property
    def schemas(self) -> dict[int, Schema]:
        return self._summary().schemas if self.finished else self._linear[0]

    @cached_property
    def channels(self) -> dict[int, Channel]:
        return self._summary().channels if self.finished else self._linear[1]

    def metadata_records(self) -> dict[str, dict]:
        """MCAP metadata records, by name."""
        if not self.finished:
            return {m.name: dict(m.metadata) for m in self._linear[2]}
        with open(self.mcap_path, "rb") as f:
            return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}

    @cached_property
    def provenance(self) -> dict[str, str]:
        return self.metadata_records().get(PROVENANCE, {})

    def topic_types(self) -> dict[str, str]:
        return {c.topic: self.schemas[c.schema_id].name for c in self.channels.values()}

    def message_counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.topic_types(), 0)
        if self.finished:
            stats = self._summary().statistics
            for cid, n in stats.channel_message_counts.items():
                counts[self.channels[cid].topic] = n
        else:
            for m in self._linear[3]:
                counts[self.channels[m.channel_id].topic] += 1
        return counts

    def messages(self, topics=None) -> Iterator[RawMessage]:
        """Serialized messages of ``topics`` (default all): in log-time order for a finished
        file, in file order (the recording order) for an unfinished one."""
        wanted = None if topics is None else set(topics)
        if not self.finished:
            for m in self._linear[3]:
                topic = self.channels[m.channel_id].topic
                if wanted is None or topic in wanted:
                    yield RawMessage(topic, m.log_time, m.publish_time, m.sequence, m.data)
            return
        with open(self.mcap_path, "rb") as f:
            for _, channel, m in make_reader(f).iter_messages(topics=wanted, log_time_order=True):
                yield RawMessage(channel.topic, m.log_time, m.publish_time, m.sequence, m.data)

    @cached_property
    def _decoder(self) -> dict:
        """topic -> decoder built from the file's own schema."""
        return {c.topic: self._decoders.decoder_for(c.message_encoding, self.schemas[c.schema_id])
                for c in self.channels.values()}

    def decode(self, raw: RawMessage):
        return self._decoder[raw.topic](raw.data)

    def decoded(self, topics=None):
        """``(RawMessage, message)`` pairs; messages decoded with the file's own schemas."""
        for raw in self.messages(topics):
            yield raw, self.decode(raw)

    def first(self, topic: str):
        """The first decoded message of ``topic``, or None."""
        return next((msg for _, msg in self.decoded([topic])), None)

    def last(self, topic: str):
        msg = None
        for _, msg in self.decoded([topic]):
            pass
        return msg

    def live_summary(self) -> dict | None:
        """The twin's own summary (``summary.json`` next to the MCAP file), when there is one."""
        path = self.mcap_path.parent / "summary.json"
        return json.loads(path.read_text()) if path.is_file() else None
