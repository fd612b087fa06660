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
Write and read rosbag2 directories with MCAP storage.

The writer uses the ``mcap`` library (zstd-compressed chunks) and ends a chunk
on :meth:`BagWriter.flush` (the recorder calls it every second of steady time),
so a killed writer leaves a file whose flushed chunks stay readable
(:func:`repair` then rebuilds the summary and ``metadata.yaml``).
Message definitions and type hashes come from rosbags' Jazzy typestore.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import errno
import os
from pathlib import Path
import re
import struct
from typing import Any, Iterator, Mapping, Sequence

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, IndexType, Writer
from rosbags.typesys import get_typestore, Stores
import zstandard

from .schemas import Converter, SchemaError, to_jazzy
from ..core.errors import UserError
from ..params.safeyaml import dump_yaml, load_yaml, load_yaml_file, YamlError

__all__ = ['BagError', 'BagWriteError', 'BagWriter', 'READ_ERRORS', 'TopicInfo', 'TYPESTORE',
           'check_msgtype', 'deserialize', 'followed', 'parse_qos', 'read_bag', 'read_metadata',
           'read_qos',
           'read_topics', 'write_metadata']

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
PROFILE = 'ros2'
# What the readers raise on a damaged file, and nothing else: MCAP framing
# (McapError, and CRCValidationError, a ValueError), record parsing (struct.error,
# UnicodeDecodeError for a corrupt string, KeyError for a record naming a schema or
# channel that does not exist, OverflowError for a length field beyond any index),
# zstd decompression, and I/O. Readers turn them into BagError; anything else is a
# bug and keeps its traceback. (The fuzz tests found each of them.)
READ_ERRORS = (McapError, CRCValidationError, struct.error, UnicodeDecodeError, KeyError,
               OverflowError, zstandard.ZstdError, OSError)
LIBRARY = 'rangeguide_ros recorder (mcap python)'
_MSGTYPE = re.compile(r'^[A-Za-z][A-Za-z0-9_]*/msg/[A-Z][A-Za-z0-9]*$')
_QOS_VALUES = {'reliability': ('reliable', 'best_effort', 'system_default', 'unknown'),
               'durability': ('volatile', 'transient_local', 'system_default', 'unknown'),
               'history': ('keep_last', 'keep_all', 'system_default', 'unknown')}


class BagError(UserError):
    """A bag that cannot be used; the message is one line for the user."""


@dataclass
class TopicInfo:
    """A recorded topic: name, ROS type (``pkg/msg/Type``), offered QoS profiles, count."""

    name: str
    msgtype: str
    qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    count: int = 0

    @property
    def type_hash(self) -> str:
        """RIHS01 hash of the Jazzy type description."""
        return TYPESTORE.hash_rihs01(self.msgtype)


def _qos_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    return dump_yaml(list(profiles), default_flow_style=False, sort_keys=False).strip() \
        if profiles else ''


class BagWriteError(BagError):
    """Writing the bag failed (disk full, file too large, I/O error); one line."""


class _FileSink:
    """
    An unbuffered file for the MCAP writer: it knows its offset and never writes late.

    (A buffered file that failed to write would flush its stale buffer on close,
    past the point the bag is cut back to after a failure.)
    """

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.offset = 0

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view)
            self.offset += n
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


# What finishes an MCAP file with no summary: DataEnd (CRC 0: not computed), a Footer
# pointing at no summary, the magic. Readers then scan the data section.
_BARE_END = (struct.pack('<BQI', 0x0F, 4, 0) + struct.pack('<BQQQI', 0x02, 20, 0, 0, 0)
             + b'\x89MCAP0\r\n')


def _pwrite_all(fd: int, data: bytes, offset: int) -> None:
    """
    Write all of ``data`` at ``offset``, or raise OSError.

    At a file-size limit or on a full disk ``pwrite`` may write part and report no
    error; a flush whose end marker is cut short would leave a bag that ends mid-record.
    """
    n = os.pwrite(fd, data, offset)
    if n != len(data):
        raise OSError(errno.ENOSPC, f'no room: {n} of {len(data)} bytes written')


class BagWriter:
    """
    Write a rosbag2 directory ``path`` (which must not exist) with one MCAP file.

    Use as a context manager; :meth:`close` writes the summary and metadata.yaml.
    A failed write (disk full, file-size limit, I/O error) raises
    :class:`BagWriteError` once: the file is cut back to its last flushed chunk
    and finished there (readable without repair), ``metadata.yaml`` records what
    it holds, and later writes are refused (``failed`` says why).

    :param path: bag directory to create.
    :param message_indexes: write MCAP message indexes (16 bytes a message); without
        them a bag is about half as large and readers scan its chunks instead.
    """

    def __init__(self, path: str | Path, *, message_indexes: bool = True) -> None:
        """Create the directory and start the MCAP file."""
        self.path = Path(path)
        if self.path.exists() or self.path.is_symlink():
            raise BagError(f'{self.path}: exists already; choose a new bag directory')
        try:
            self.path.mkdir(parents=True)
        except OSError as err:
            raise BagError(f'{self.path}: cannot create the bag directory: '
                           f'{err.strerror or err}') from None
        self.mcap_path = self.path / f'{self.path.name}_0.mcap'
        self.failed: str | None = None
        self.topics: dict[str, TopicInfo] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.start: int | None = None
        self.end: int | None = None
        self._closed = False
        try:
            self._sink = _FileSink(self.mcap_path)
            index = IndexType.ALL if message_indexes else IndexType.ALL & ~IndexType.MESSAGE
            self._writer = Writer(self._sink, compression=CompressionType.ZSTD,
                                  chunk_size=4 * 1024 * 1024, index_types=index)
            self._writer.start(profile=PROFILE, library=LIBRARY)
        except OSError as err:
            raise BagError(f'{self.mcap_path}: cannot write: {err.strerror or err}') from None
        self._flushed = (self._sink.offset, {}, None, None)   # offset, counts, start, end

    def add_topic(self, name: str, msgtype: str,
                  qos_profiles: Sequence[Mapping[str, Any]] = ()) -> None:
        """Register a topic before writing to it; ``msgtype`` like ``sensor_msgs/msg/Range``."""
        if name in self.topics:
            return
        if msgtype not in TYPESTORE.fielddefs:
            raise BagError(f'unknown message type {msgtype!r} for {name}')
        if msgtype not in self._schemas:
            msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding='ros2msg', data=msgdef.encode())
        info = TopicInfo(name, msgtype, [dict(q) for q in qos_profiles])
        self._guarded(lambda: self._register(name, msgtype, info))
        self.topics[name] = info
        self.flush()

    def _register(self, name: str, msgtype: str, info: TopicInfo) -> None:
        self._channels[name] = self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': _qos_yaml(info.qos_profiles),
                      'topic_type_hash': info.type_hash})

    def _guarded(self, action: Any) -> None:
        """Run a write; on an OSError cut the bag back to its last flush and finish it."""
        if self.failed is not None:
            raise BagWriteError(self.failed)
        try:
            action()
        except OSError as err:
            self.failed = (f'{self.mcap_path}: write failed ({err.strerror or err}); '
                           'the bag is kept as of its last flush')
            self._finish_at_last_flush()
            raise BagWriteError(self.failed) from None
        except BaseException:
            # interrupted inside a write (a signal's KeyboardInterrupt): the writer's state
            # is unknown, so the bag ends at its last flush, as after a failed write
            self.failed = (f'{self.mcap_path}: interrupted inside a write; the bag is kept '
                           'as of its last flush')
            self._finish_at_last_flush()
            raise

    def _finish_at_last_flush(self) -> None:
        offset, counts, start, end = self._flushed
        fd = self._sink.fd
        try:
            _pwrite_all(fd, _BARE_END, offset)    # within what the last flush allocated
            os.ftruncate(fd, offset + len(_BARE_END))
            os.fsync(fd)
        except OSError:
            pass        # no room even for 50 bytes: the flushed prefix stays, `repair` ends it
        self._sink.close()
        self._closed = True
        for name, info in self.topics.items():
            info.count = counts.get(name, 0)
        self.start, self.end = start, end
        try:
            write_metadata(self.path, self.mcap_path.name, list(self.topics.values()),
                           start or 0, end or 0)
        except OSError:
            pass

    def write(self, topic: str, log_time: int, data: bytes) -> None:
        """
        Append one CDR-serialized message received at ``log_time`` [ns].

        :raises BagWriteError: the first write that fails, and every one after it.
        """
        info = self.topics[topic]
        self._guarded(lambda: self._writer.add_message(
            channel_id=self._channels[topic], log_time=log_time, publish_time=log_time,
            data=bytes(data), sequence=info.count))
        info.count += 1
        self.start = log_time if self.start is None else min(self.start, log_time)
        self.end = log_time if self.end is None else max(self.end, log_time)

    def flush(self) -> None:
        """
        Write the chunk in progress to disk (and fsync), so a crash cannot take it.

        :raises BagWriteError: if it cannot be written.
        """
        self._guarded(self._flush)

    def _flush(self) -> None:
        self._writer.flush()
        # End the file here already (the next chunk overwrites it): the 50 bytes a
        # failure needs to finish the bag are then allocated, so even a full disk
        # leaves it readable, and so does a killed process (unless mid-chunk).
        _pwrite_all(self._sink.fd, _BARE_END, self._sink.offset)   # all 50 bytes, or a failure
        os.fsync(self._sink.fd)
        self._flushed = (self._sink.offset, {n: t.count for n, t in self.topics.items()},
                         self.start, self.end)

    @property
    def flushed_counts(self) -> dict[str, int]:
        """Messages per topic that are on disk (as of the last flush)."""
        return dict(self._flushed[1])

    def close(self) -> None:
        """
        Finish the MCAP file (summary, indexes) and write metadata.yaml.

        :raises BagWriteError: if the summary cannot be written (the bag is then kept
            as of its last flush).
        """
        if self._closed:
            return
        self._guarded(self._writer.finish)
        self._closed = True
        self._sink.close()
        write_metadata(self.path, self.mcap_path.name, list(self.topics.values()),
                       self.start or 0, self.end or 0)

    def __enter__(self) -> BagWriter:
        """Return self."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag, also after an error."""
        self.close()


def write_metadata(bag: Path, mcap_name: str, topics: Sequence[TopicInfo], start: int,
                   end: int) -> Path:
    """Write a rosbag2 version-9 ``metadata.yaml`` (what ``ros2 bag info`` reads)."""
    count = sum(t.count for t in topics)
    duration = max(0, end - start)
    info = {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                'serialization_format': 'cdr',
                                'offered_qos_profiles': t.qos_profiles,
                                'type_description_hash': t.type_hash},
             'message_count': t.count}
            for t in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [mcap_name],
        'files': [{'path': mcap_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': {},
        'ros_distro': 'jazzy',
    }
    path = bag / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(dump_yaml({'rosbag2_bagfile_information': info}, sort_keys=False))
    tmp.replace(path)
    return path


def followed(path: Path) -> Path:
    """
    Return ``path`` with its symbolic links followed.

    :raises BagError: one line, for a link loop (``x.mcap -> x.mcap``) or one that
        cannot be followed (Python raises ``RuntimeError`` or ``OSError`` there).
    """
    try:
        return path.resolve()
    except (RuntimeError, OSError) as err:
        raise BagError(f'{path}: a symbolic link that cannot be followed (a loop?): '
                       f'{type(err).__name__}') from None


def _inside(bag: Path, path: Path) -> Path:
    """Return ``path`` if it is a regular file that stays inside ``bag``, else refuse."""
    root = followed(bag)
    real = followed(path)
    if real != root and root not in real.parents:
        raise BagError(f'{path}: leads outside the bag directory {bag} (refused)')
    if not real.is_file():
        raise BagError(f'{path}: not a regular file')
    return path


def read_metadata(bag: Path) -> dict[str, Any] | None:
    """
    Return ``rosbag2_bagfile_information`` of ``bag/metadata.yaml`` (None if absent).

    :raises BagError: one line for hostile or malformed metadata (read with limits).
    """
    path = bag / 'metadata.yaml'
    if not path.exists() and not path.is_symlink():
        return None
    _inside(bag, path)
    try:
        tree = load_yaml_file(path)
    except YamlError as err:
        raise BagError(str(err)) from None
    info = tree.get('rosbag2_bagfile_information') if isinstance(tree, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{path}: no rosbag2_bagfile_information mapping')
    return info


def _mcap_file(bag: Path) -> Path:
    """
    Return the bag's MCAP file: the one ``metadata.yaml`` names, else the only ``*.mcap``.

    Every path must stay inside the bag directory (no ``..``, no absolute path, no
    symlink leading out).
    """
    followed(bag)               # a link loop is said as one, not as "no such bag"
    if bag.suffix == '.mcap' and (bag.is_file() or bag.is_symlink()):
        return _inside(bag.parent, bag)
    if not bag.is_dir():
        raise BagError(f'{bag}: no such bag directory')
    info = read_metadata(bag)
    names = info.get('relative_file_paths') if info is not None else None
    if names is not None:
        if not (isinstance(names, list) and len(names) == 1 and isinstance(names[0], str)):
            raise BagError(f'{bag}/metadata.yaml: relative_file_paths must name one MCAP file, '
                           f'got {str(names)[:80]}')
        rel = Path(names[0])
        if rel.is_absolute() or '..' in rel.parts:
            raise BagError(f'{bag}/metadata.yaml: file path {names[0][:80]!r} leads outside '
                           'the bag directory (refused)')
        return _inside(bag, bag / rel)
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{bag}: expected one .mcap file, found {len(files)}')
    return _inside(bag, files[0])


def read_bag(bag: str | Path,
             topics: Sequence[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """
    Yield ``(topic, msgtype, log_time [ns], cdr bytes)`` in log-time order.

    :raises BagError: one line, for a missing, empty, truncated or corrupt bag.
    """
    path = _mcap_file(Path(bag))
    converters: dict[int, Converter | None] = {}    # by schema id: another distribution's
    try:
        with open(path, 'rb') as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(topics=topics,
                                                                 log_time_order=True):
                if schema.id not in converters:
                    converters[schema.id] = _converter(path, schema)
                convert, data = converters[schema.id], message.data
                if convert is not None:
                    try:
                        data = convert(data)
                    except Exception as err:  # noqa: B902 - the bag's schema decides
                        raise BagError(f'{path}: corrupt {schema.name} message for the schema '
                                       f'it carries ({type(err).__name__}: {err})') from None
                yield channel.topic, schema.name, message.log_time, data
    except READ_ERRORS as err:
        raise BagError(f'{path}: unreadable MCAP ({type(err).__name__}: {err}); '
                       f'try the repair command') from err


def _converter(path: Path, schema: Schema) -> Converter | None:
    """Return the conversion of a schema of another distribution to Jazzy (None: Jazzy's)."""
    if schema.encoding != 'ros2msg' or schema.name not in TYPESTORE.fielddefs:
        return None           # refused by name where it is read (check_msgtype)
    try:
        return to_jazzy(schema.name, schema.data.decode('utf-8', errors='replace'), TYPESTORE)
    except SchemaError as err:
        raise BagError(f'{path}: {err}') from None


def _channels(bag: str | Path) -> list[tuple[Any, str]]:
    """Return (channel, schema name) of every channel: from the summary, else by scanning."""
    path = _mcap_file(Path(bag))
    try:
        with open(path, 'rb') as f:
            summary = make_reader(f).get_summary()
            if summary is not None:
                return [(c, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas
                         else '') for c in summary.channels.values()]
            f.seek(0)          # a bag finished without summary: scan its records
            schemas, channels = {}, []
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels.append(record)
            return [(c, schemas.get(c.schema_id, '')) for c in channels]
    except READ_ERRORS as err:
        raise BagError(f'{path}: unreadable MCAP ({type(err).__name__}: {err}); '
                       'try the repair command') from err


def check_msgtype(topic: str, msgtype: str) -> str:
    """
    Return ``msgtype`` if it names a Jazzy message (``pkg/msg/Type``) the typestore knows.

    :raises BagError: one line otherwise (a hostile or foreign schema name).
    """
    if not (isinstance(msgtype, str) and _MSGTYPE.match(msgtype)
            and msgtype in TYPESTORE.fielddefs):
        raise BagError(f'{topic}: unknown message type {str(msgtype)[:80]!r} '
                       '(expected a ROS 2 Jazzy pkg/msg/Type)')
    return msgtype


def read_topics(bag: str | Path) -> dict[str, str]:
    """
    Return ``{topic: msgtype}`` of a bag.

    :raises BagError: for an unreadable bag or a type name that is not a Jazzy message.
    """
    return {c.topic: check_msgtype(c.topic, name) for c, name in _channels(bag)}


def parse_qos(topic: str, text: str) -> list[dict[str, Any]]:
    """
    Parse a channel's ``offered_qos_profiles`` metadata (YAML, read with limits).

    :raises BagError: one line unless it is a list of mappings of known policy values.
    """
    try:
        profiles = load_yaml(text or '[]', max_bytes=65536, max_nodes=10_000) or []
    except YamlError as err:
        raise BagError(f'{topic}: offered_qos_profiles: {err}') from None
    if not isinstance(profiles, list) or not all(isinstance(p, dict) for p in profiles):
        raise BagError(f'{topic}: offered_qos_profiles must be a list of mappings')
    for p in profiles:
        for key, allowed in _QOS_VALUES.items():
            value = p.get(key, allowed[0])
            if not (value in allowed or type(value) is int):   # older rosbag2 wrote enums
                raise BagError(f'{topic}: offered_qos_profiles: {key} {str(value)[:40]!r} '
                               f'is not one of {", ".join(allowed)}')
    return profiles


def read_qos(bag: str | Path) -> dict[str, list[dict[str, Any]]]:
    """
    Return each topic's recorded offered QoS profiles (rosbag2 v9 dicts).

    :raises BagError: one line for hostile or malformed QoS metadata.
    """
    return {c.topic: parse_qos(c.topic, c.metadata.get('offered_qos_profiles', ''))
            for c, _ in _channels(bag)}


def deserialize(data: bytes, msgtype: str) -> Any:
    """Decode CDR bytes with rosbags' Jazzy typestore (no rclpy)."""
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except Exception as err:  # noqa: B902 - any decoding failure is corrupt input
        raise BagError(f'corrupt {msgtype} message ({type(err).__name__})') from err
