# Copyright 2026 The rangeguide_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Repair a damaged bag, conservatively: never destroy data, never touch an intact bag.

A killed recorder leaves an MCAP file without summary and footer, maybe with a
half-written chunk at its end, and no ``metadata.yaml``; a bad disk can corrupt
a chunk in the middle. :func:`repair_bag`:

* leaves an intact bag alone ("nothing to repair"; a missing ``metadata.yaml``
  is written, the MCAP file is not touched), so a second run on a repaired bag
  changes nothing; intact means every record parses with its CRCs and every
  message index entry points at its message (a corrupt index is rebuilt);
* otherwise reads the file record by record; at damage it searches forward for
  the next record that parses (CRC-checked), so data after a corrupt chunk in
  the middle is salvaged too;
* writes a new, finished MCAP file (summary and indexes) in a fresh temporary
  directory inside the bag, and only then moves the original aside under a
  name that is not taken yet (``X.mcap.damaged``, ``X.mcap.damaged.1``, ...):
  no run ever overwrites or deletes an original.
"""

from __future__ import annotations

from dataclasses import dataclass
import io
from pathlib import Path
import shutil
import struct
import tempfile

from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, MessageIndex, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
import zstandard

from .storage import (_mcap_file, BagError, BagWriter, check_msgtype, parse_qos, READ_ERRORS,
                      read_metadata, TopicInfo, write_metadata)

__all__ = ['RepairReport', 'repair_bag']

MAGIC = b'\x89MCAP0\r\n'
# opcodes a record of the data section can start with
_OPCODES = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B, 0x0C, 0x0D,
            0x0E, 0x0F}
_RECORD_LIMIT = 1 << 30


@dataclass(frozen=True)
class RepairReport:
    """
    What :func:`repair_bag` did: messages kept per topic, what it skipped.

    ``repaired`` is False for an intact bag (nothing was changed); ``damaged`` is
    where the original now lies (None if untouched); ``skipped`` the damaged
    stretches [(offset, length)] the salvage jumped over.
    """

    messages: dict[str, int]
    stopped_by: str
    bytes_read: int
    bytes_total: int
    repaired: bool = True
    damaged: Path | None = None
    skipped: tuple[tuple[int, int], ...] = ()

    @property
    def total(self) -> int:
        """Return the number of messages kept."""
        return sum(self.messages.values())


def _chunk_messages(chunk: Chunk) -> dict[int, tuple[int, int]]:
    """Return {offset: (channel id, log time)} of the messages in a chunk's records."""
    if chunk.compression == 'zstd':
        data = zstandard.ZstdDecompressor().decompress(chunk.data,
                                                       max_output_size=chunk.uncompressed_size)
    elif chunk.compression == '':
        data = chunk.data
    else:
        return {}                             # other compressions: offsets are not checked
    out, pos = {}, 0
    while pos + 9 <= len(data):
        opcode, length = data[pos], struct.unpack_from('<Q', data, pos + 1)[0]
        if opcode == 0x05 and length >= 22:
            channel, = struct.unpack_from('<H', data, pos + 9)
            log_time, = struct.unpack_from('<Q', data, pos + 15)
            out[pos] = (channel, log_time)
        pos += 9 + length
    return out


def _intact(path: Path) -> dict[str, int] | None:
    """
    Return messages per topic if the file is a finished, fully readable MCAP, else None.

    Fully readable: every record parses with its CRCs, and every message index entry
    points at a message of its channel and log time in the chunk before it (readers
    that seek by index would otherwise read garbage from an intact-looking file).
    """
    try:
        with open(path, 'rb') as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                return None
            counts: dict[str, int] = {c.topic: 0 for c in summary.channels.values()}
            f.seek(0)
            in_chunk: dict[int, tuple[int, int]] = {}
            for record in StreamReader(f, validate_crcs=True, emit_chunks=True,
                                       record_size_limit=_RECORD_LIMIT).records:
                if isinstance(record, Chunk):
                    for chunk_record in breakup_chunk(record, validate_crc=True):
                        if isinstance(chunk_record, Message):
                            counts[summary.channels[chunk_record.channel_id].topic] += 1
                    in_chunk = _chunk_messages(record)
                elif isinstance(record, MessageIndex):
                    if in_chunk and any(in_chunk.get(offset) != (record.channel_id, log_time)
                                        for log_time, offset in record.records):
                        return None
                elif isinstance(record, Message):
                    counts[summary.channels[record.channel_id].topic] += 1
            return counts
    except READ_ERRORS:
        return None


def _parse_one(data: bytes) -> list:
    """Parse one whole record (a chunk gives its records); raise on any damage."""
    out = []
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=True, validate_crcs=True,
                                   record_size_limit=_RECORD_LIMIT).records:
            out.append(record)
    except EndOfFile:
        if not out:         # the stream ends after the one record: that is the normal end
            raise
    return out


def _salvage(blob: bytes) -> tuple[dict[int, Schema], dict[int, Channel], list[Message], str,
                                   int, list[tuple[int, int]]]:
    """Read every record that parses; at damage, search forward for the next one."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    skipped: list[tuple[int, int]] = []
    pos = len(MAGIC) if blob.startswith(MAGIC) else 0
    end = len(blob) - len(MAGIC) if blob.endswith(MAGIC) and len(blob) > 2 * len(MAGIC) \
        else len(blob)
    bad_from: int | None = None
    stopped = 'end of file'
    while pos + 9 <= end:
        opcode = blob[pos]
        length = struct.unpack_from('<Q', blob, pos + 1)[0]
        records = None
        if opcode in _OPCODES and length <= min(end - pos - 9, _RECORD_LIMIT):
            try:
                records = _parse_one(blob[pos:pos + 9 + length])
            except READ_ERRORS:
                records = None
        if records is None:
            if bad_from is None:
                bad_from = pos
            pos += 1             # damaged here: look for the next record that parses
            continue
        if bad_from is not None:
            skipped.append((bad_from, pos - bad_from))
            bad_from = None
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                messages.append(record)
        pos += 9 + length
    if bad_from is not None or pos < end:
        start = bad_from if bad_from is not None else pos
        skipped.append((start, len(blob) - start))
        stopped = 'a damaged or truncated tail'
    if skipped and stopped == 'end of file':
        stopped = f'{len(skipped)} damaged stretch(es), data after them salvaged'
    return schemas, channels, messages, stopped, pos, skipped


def _free_name(path: Path) -> Path:
    """Return ``X.mcap.damaged``, or ``.damaged.1``, ... whichever does not exist yet."""
    candidate = path.with_name(path.name + '.damaged')
    k = 0
    while candidate.exists() or candidate.is_symlink():
        k += 1
        candidate = path.with_name(f'{path.name}.damaged.{k}')
    return candidate


def repair_bag(bag: str | Path) -> RepairReport:
    """
    Repair a bag directory (or the MCAP file in one); see the module docstring.

    :raises BagError: one line if there is no MCAP file, nothing readable in it, or a
        path leads outside the bag.
    """
    bag = Path(bag)
    if bag.suffix == '.mcap' and bag.is_file():
        bag = bag.parent
    path = _mcap_file(bag)
    size = path.stat().st_size
    counts = _intact(path)
    if counts is not None:
        if read_metadata(bag) is None:          # an intact file: only the metadata is new
            with open(path, 'rb') as f:
                summary = make_reader(f).get_summary()
            stats = summary.statistics
            infos = [TopicInfo(c.topic,
                               check_msgtype(c.topic, summary.schemas[c.schema_id].name),
                               parse_qos(c.topic, c.metadata.get('offered_qos_profiles', '')),
                               counts[c.topic]) for c in summary.channels.values()]
            write_metadata(bag, path.name, infos,
                           stats.message_start_time if stats else 0,
                           stats.message_end_time if stats else 0)
        return RepairReport(counts, 'nothing to repair', size, size, repaired=False)
    blob = path.read_bytes()
    schemas, channels, messages, stopped, offset, skipped = _salvage(blob)
    if not skipped and stopped == 'end of file':
        stopped = 'every record parsed: indexes rebuilt'
    if not channels:
        raise BagError(f'{path}: no readable channel record; nothing to repair')
    work = Path(tempfile.mkdtemp(prefix='.repair-', dir=bag))   # fresh, never a symlink
    try:
        writer = BagWriter(work / 'bag')
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue                  # its schema record was lost: cannot be typed
            try:
                qos = parse_qos(channel.topic, channel.metadata.get('offered_qos_profiles', ''))
            except BagError:
                qos = []                  # hostile QoS metadata: drop it, keep the messages
            try:
                writer.add_topic(channel.topic, schema.name, qos)
            except BagError:
                continue                  # a type the typestore does not know
        topic_of = {cid: c.topic for cid, c in channels.items() if c.topic in writer.topics}
        for msg in sorted(messages, key=lambda m: (m.log_time, m.channel_id, m.sequence)):
            if msg.channel_id in topic_of:
                writer.write(topic_of[msg.channel_id], msg.log_time, msg.data)
        writer.close()
        # only now touch the bag: the original goes aside under a name not yet taken
        damaged = _free_name(path)
        path.rename(damaged)
        writer.mcap_path.rename(path)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    infos = list(writer.topics.values())
    write_metadata(bag, path.name, infos, writer.start or 0, writer.end or 0)
    return RepairReport({t.name: t.count for t in infos}, stopped, offset, size,
                        damaged=damaged, skipped=tuple(skipped))
