"""
Repair a bag whose writer was killed: keep every complete record, rebuild the rest.

A killed recorder leaves an MCAP file without summary and footer, maybe with a
half-written chunk at its end, and no ``metadata.yaml``. :func:`repair_bag`
reads the file record by record until the damage, writes a new, finished
MCAP file with the same schemas, channels and messages (summary and indexes
included), keeps the damaged original beside it as ``*.mcap.damaged``, and
writes ``metadata.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import shutil

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
import yaml

from .storage import _mcap_file, BagError, BagWriter, READ_ERRORS, write_metadata

__all__ = ['RepairReport', 'repair_bag']


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_bag` kept: messages per topic and where reading stopped."""

    messages: dict[str, int]
    stopped_by: str
    bytes_read: int
    bytes_total: int

    @property
    def total(self) -> int:
        """Return the number of messages kept."""
        return sum(self.messages.values())


def _salvage(path: Path) -> tuple[dict[int, Schema], dict[int, Channel], list[Message], str, int]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    stopped = 'end of file'
    with open(path, 'rb') as f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=1 << 30)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except READ_ERRORS as err:
            stopped = f'{type(err).__name__} (damaged or truncated tail)'
        offset = f.tell()
    return schemas, channels, messages, stopped, offset


def repair_bag(bag: str | Path) -> RepairReport:
    """
    Rebuild the MCAP summary and ``metadata.yaml`` of a damaged bag directory.

    :raises BagError: if the bag has no MCAP file or no readable record at all.
    """
    bag = Path(bag)
    path = _mcap_file(bag)
    total = path.stat().st_size
    schemas, channels, messages, stopped, offset = _salvage(path)
    if not channels:
        raise BagError(f'{path}: no readable channel record; nothing to repair')
    tmp_dir = bag / '.repair'
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    writer = BagWriter(tmp_dir)
    try:
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue                  # its schema record was lost: cannot be typed
            try:
                qos = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '') or '[]')
            except yaml.YAMLError:
                qos = []
            writer.add_topic(channel.topic, schema.name, qos if isinstance(qos, list) else [])
        topic_of = {cid: c.topic for cid, c in channels.items() if c.topic in writer.topics}
        for msg in sorted(messages, key=lambda m: m.log_time):
            if msg.channel_id in topic_of:
                writer.write(topic_of[msg.channel_id], msg.log_time, msg.data)
        writer.close()
    except BaseException:
        shutil.rmtree(tmp_dir, ignore_errors=True)   # the damaged original stays untouched
        raise
    # only now touch the bag: keep the original beside the repaired file
    path.replace(path.with_name(path.name + '.damaged'))
    writer.mcap_path.replace(path)
    shutil.rmtree(tmp_dir)
    infos = list(writer.topics.values())
    write_metadata(bag, path.name, infos, writer.start or 0, writer.end or 0)
    return RepairReport({t.name: t.count for t in infos}, stopped, offset, total)
