"""Finalise the bag of a killed recorder, and say what was lost (no ROS).

A recorder killed mid-run leaves an MCAP file without its summary and footer
(so rosbags, ``ros2 bag`` and most tools refuse it) and possibly a torn last
chunk. :func:`recover` keeps every complete chunk, rewrites the file as a
finished one (the original is kept as ``<file>.unfinished``), rewrites
metadata.yaml from what is really there and reports the loss: the bytes of the
torn chunk, the steps of the run the bag does not hold (the provenance record
says how many the run was configured for; a recorder killed before its first
chunk loses all of them) and, per topic, the messages it lacks
(:class:`oswec_ros.record.loss.LossLedger`). A bag whose recorder is still
alive (it holds the bag's lock) is refused: recovering it would rename the file
being written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .bag import LOCK_NAME, bag_is_being_recorded, bag_metadata, write_metadata_yaml
from .loss import ledger_of, recorded_topics
from .reader import Bag, BagError, scan_records
from ..messages import stamp_of
from .schema import TopicInfo


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover` kept, and what the bag lacks."""

    path: Path
    messages: dict              # topic -> messages kept
    chunks: int                 # complete chunks kept
    discarded_bytes: int        # torn data at the end of the file
    last_step: int | None       # last /flap_state step kept
    last_time: float | None     # [s] its simulation time
    expected_steps: int | None  # steps the run was configured for (provenance)
    backup: Path | None         # the original file, kept
    lost: dict = None           # topic -> messages the bag lacks (LossLedger.lost)
    loss_text: str = ""         # LossLedger.text()

    @property
    def lost_steps(self) -> int | None:
        """Flap states of the run after the last one kept (all n + 1 when none was kept) [-]."""
        if self.expected_steps is None:
            return None
        if self.last_step is None:
            return self.expected_steps + 1
        return max(0, self.expected_steps - self.last_step)

    def text(self) -> str:
        lines = [f"recovered {self.path}: {sum(self.messages.values())} messages in {self.chunks} complete "
                 f"chunks; {self.discarded_bytes} bytes of a torn chunk discarded"]
        if self.last_step is not None:
            lines.append(f"  /flap_state up to step {self.last_step} (t = {self.last_time:.1f} s)")
        first = 0 if self.last_step is None else self.last_step + 1
        if self.lost_steps:
            lines.append(f"  LOST: steps {first}-{self.expected_steps} of the "
                         f"{self.expected_steps}-step run are not in the bag")
        elif self.expected_steps is None:
            lines.append("  the run's length is unknown (no dt/duration in the provenance): lost steps not counted")
        if self.loss_text:
            lines.append(self.loss_text)
        if self.backup is not None:
            lines.append(f"  the unfinished original is kept as {self.backup}")
        return "\n".join(lines)


def recover(path: str | Path) -> Recovery:
    """Finalise an unfinished bag in place (folder or .mcap). A finished bag is left as it is."""
    bag = Bag(path)
    if bag_is_being_recorded(bag.mcap_path.parent):
        raise BagError(f"{bag.mcap_path}: a recorder is still writing it (it holds "
                       f"{bag.mcap_path.parent / LOCK_NAME}): stop it first")
    if bag.finished:
        raise BagError(f"{bag.mcap_path}: finished already, nothing to recover")
    scan = scan_records(bag.mcap_path)
    topics = recorded_topics(bag)  # before metadata.yaml is rewritten from what is left
    backup = bag.mcap_path.with_name(bag.mcap_path.name + ".unfinished")
    os.replace(bag.mcap_path, backup)
    tmp = bag.mcap_path.with_name(bag.mcap_path.name + ".tmp")
    unfinished = Bag(backup)
    counts, span = _rewrite(unfinished, tmp)
    os.replace(tmp, bag.mcap_path)
    ledger = ledger_of(unfinished, topics)
    if bag.metadata is not None:
        topics = [(_topic_info(unfinished, c), counts[c.topic]) for c in unfinished.channels.values()]
        write_metadata_yaml(bag.path, bag_metadata(bag.mcap_path.name, topics, *span, complete=False,
                                                   extra={"oswec_ros.recovered": "true", **ledger.metadata()}))
    last = unfinished.last("/flap_state")
    return Recovery(
        path=bag.path, messages=counts, chunks=scan.chunks, discarded_bytes=scan.size - scan.valid_bytes,
        last_step=None if last is None else int(last.step),
        last_time=None if last is None else stamp_of(last),
        expected_steps=ledger.expected_steps, backup=backup, lost=ledger.lost(), loss_text=ledger.text())


def _topic_info(bag: Bag, channel) -> TopicInfo:
    """The TopicInfo of a recorded channel, from the file itself (so recovery needs no ROS)."""
    import yaml
    schema = bag.schemas[channel.schema_id]
    qos = yaml.safe_load(channel.metadata.get("offered_qos_profiles", "[{}]")) or [{}]
    return TopicInfo(channel.topic, schema.name, schema.data.decode(),
                     channel.metadata.get("topic_type_hash", ""), qos[0])


def _rewrite(src: Bag, dst: Path) -> tuple[dict, tuple]:
    """Copy schemas, channels, metadata records and messages of ``src`` into a finished file."""
    with open(dst, "wb") as f:
        out = Writer(f, compression=CompressionType.ZSTD)
        out.start(profile="ros2", library="oswec_ros recover (mcap python)")
        schema_ids = {sid: out.register_schema(s.name, s.encoding, s.data) for sid, s in src.schemas.items()}
        channel_ids = {cid: out.register_channel(c.topic, c.message_encoding, schema_ids[c.schema_id],
                                                 metadata=dict(c.metadata))
                       for cid, c in src.channels.items()}
        for name, data in src.metadata_records().items():
            out.add_metadata(name, data)
        counts = dict.fromkeys((c.topic for c in src.channels.values()), 0)
        start = end = None
        topic_ids = {c.topic: cid for cid, c in src.channels.items()}
        for m in src.messages():
            out.add_message(channel_ids[topic_ids[m.topic]], log_time=m.log_time, data=m.data,
                            publish_time=m.publish_time, sequence=m.sequence)
            counts[m.topic] += 1
            start = m.log_time if start is None else min(start, m.log_time)
            end = m.log_time if end is None else max(end, m.log_time)
        out.finish()
    return counts, (start, end)
