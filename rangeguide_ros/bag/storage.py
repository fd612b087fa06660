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
import os
from pathlib import Path
import struct
from typing import Any, BinaryIO, Iterator, Mapping, Sequence

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.stream_reader import CRCValidationError
from mcap.writer import CompressionType, Writer
from rosbags.typesys import get_typestore, Stores
import yaml
import zstandard

from ..core.errors import UserError

__all__ = ['BagError', 'BagWriter', 'READ_ERRORS', 'TopicInfo', 'TYPESTORE', 'deserialize',
           'read_bag',
           'read_qos', 'read_topics', 'write_metadata']

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
PROFILE = 'ros2'
# What the readers raise on a damaged file, and nothing else: MCAP framing
# (McapError, and CRCValidationError, a ValueError), record parsing (struct.error,
# UnicodeDecodeError for a corrupt string, KeyError for a record naming a schema or
# channel that does not exist), zstd decompression, and I/O. Readers turn them into
# BagError; anything else is a bug and keeps its traceback.
READ_ERRORS = (McapError, CRCValidationError, struct.error, UnicodeDecodeError, KeyError,
               zstandard.ZstdError, OSError)
LIBRARY = 'rangeguide_ros recorder (mcap python)'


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
    return yaml.safe_dump(list(profiles), default_flow_style=False, sort_keys=False).strip() \
        if profiles else ''


class BagWriter:
    """
    Write a rosbag2 directory ``path`` (which must not exist) with one MCAP file.

    Use as a context manager; :meth:`close` writes the summary and metadata.yaml.

    :param path: bag directory to create.
    """

    def __init__(self, path: str | Path) -> None:
        """Create the directory and start the MCAP file."""
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already; choose a new bag directory')
        self.path.mkdir(parents=True)
        self.mcap_path = self.path / f'{self.path.name}_0.mcap'
        self._stream: BinaryIO = open(self.mcap_path, 'wb')
        self._writer = Writer(self._stream, compression=CompressionType.ZSTD,
                              chunk_size=4 * 1024 * 1024)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self.topics: dict[str, TopicInfo] = {}
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.start: int | None = None
        self.end: int | None = None
        self._closed = False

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
        self._channels[name] = self._writer.register_channel(
            topic=name, message_encoding='cdr', schema_id=self._schemas[msgtype],
            metadata={'offered_qos_profiles': _qos_yaml(info.qos_profiles),
                      'topic_type_hash': info.type_hash})
        self.topics[name] = info
        self._writer.flush()

    def write(self, topic: str, log_time: int, data: bytes) -> None:
        """Append one CDR-serialized message received at ``log_time`` [ns]."""
        self._writer.add_message(channel_id=self._channels[topic], log_time=log_time,
                                 publish_time=log_time, data=bytes(data),
                                 sequence=self.topics[topic].count)
        self.topics[topic].count += 1
        self.start = log_time if self.start is None else min(self.start, log_time)
        self.end = log_time if self.end is None else max(self.end, log_time)

    def flush(self) -> None:
        """Write the chunk in progress to disk (and fsync), so a crash cannot take it."""
        self._writer.flush()
        os.fsync(self._stream.fileno())

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes) and write metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._stream.close()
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
    tmp.write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    tmp.replace(path)
    return path


def _mcap_file(bag: Path) -> Path:
    if bag.is_file() and bag.suffix == '.mcap':
        return bag
    if not bag.is_dir():
        raise BagError(f'{bag}: no such bag directory')
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f'{bag}: expected one .mcap file, found {len(files)}')
    return files[0]


def read_bag(bag: str | Path,
             topics: Sequence[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """
    Yield ``(topic, msgtype, log_time [ns], cdr bytes)`` in log-time order.

    :raises BagError: one line, for a missing, empty, truncated or corrupt bag.
    """
    path = _mcap_file(Path(bag))
    try:
        with open(path, 'rb') as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(topics=topics,
                                                                 log_time_order=True):
                yield channel.topic, schema.name, message.log_time, message.data
    except READ_ERRORS as err:
        raise BagError(f'{path}: unreadable MCAP ({type(err).__name__}: {err}); '
                       f'try the repair command') from err


def _summary(bag: str | Path) -> Any:
    path = _mcap_file(Path(bag))
    try:
        with open(path, 'rb') as f:
            return make_reader(f).get_summary()
    except READ_ERRORS as err:
        raise BagError(f'{path}: unreadable MCAP ({type(err).__name__}: {err})') from err


def read_topics(bag: str | Path) -> dict[str, str]:
    """Return ``{topic: msgtype}`` of a bag's MCAP summary."""
    summary = _summary(bag)
    if summary is None:
        raise BagError(f'{bag}: no summary (unfinished bag?); try the repair command')
    return {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}


def read_qos(bag: str | Path) -> dict[str, list[dict[str, Any]]]:
    """Return each topic's recorded offered QoS profiles (rosbag2 v9 dicts)."""
    summary = _summary(bag)
    if summary is None:
        return {}
    return {c.topic: yaml.safe_load(c.metadata.get('offered_qos_profiles') or '[]') or []
            for c in summary.channels.values()}


def deserialize(data: bytes, msgtype: str) -> Any:
    """Decode CDR bytes with rosbags' Jazzy typestore (no rclpy)."""
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except Exception as err:  # noqa: B902 - any decoding failure is corrupt input
        raise BagError(f'corrupt {msgtype} message ({type(err).__name__})') from err
