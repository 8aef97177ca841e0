"""rosbag2 MCAP bags split into several files, and raw streaming access (no rclpy).

``SplitBagWriter`` writes what ``ros2 bag record -s mcap --max-bag-size /
--max-bag-duration`` writes on Jazzy: one directory with ``metadata.yaml``
(version 9, ``type_description_hash`` per topic) listing ``<name>_0.mcap``,
``<name>_1.mcap``, ... (relative paths), each file a complete MCAP file with
its own schemas and channels, as Jazzy's MCAP storage plugin writes them:
``ros2msg`` schemas, ``cdr`` messages, channel metadata
``offered_qos_profiles`` and ``topic_type_hash`` (RIHS01, computed by rosbags),
a ``rosbag2`` metadata record (``serialized_metadata``: the bag's metadata as
YAML, ``ROS_DISTRO``) and messages in non-decreasing log time (a write that
goes back in time is refused). It is the suite's one bag writer, split or not.
``STORAGE_PRESETS`` are the plugin's ``--storage-preset-profile`` values.
rosbags' ``Writer`` cannot split, so the files are written with the ``mcap``
library and the metadata here (same layout rosbags writes, version 9).

Chunks are small (``chunk_size``) so that a writer killed before ``close``
loses little: ``recover`` keeps every message of the complete chunks.

``iter_raw`` streams a bag's messages as raw CDR in log-time order (one chunk
at a time, bounded memory) with each topic's type and recorded QoS.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass
from io import StringIO
from pathlib import Path
from typing import Dict, Iterable, Iterator, List, NamedTuple, Optional, Sequence, Union

import mcap.writer
import zstandard
from mcap.writer import CompressionType, Writer as McapFileWriter
from rosbags.interfaces import Qos
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from nmr_msgs_util.bag_io import TYPESTORE, BagError
from nmr_msgs_util.conversions import NS_PER_S

DEFAULT_CHUNK_SIZE = 256 * 1024
RECORD_OVERHEAD = 31 + 16  # bytes of an MCAP Message record besides its data, plus its index entry
ROS_DISTRO = 'jazzy'


@dataclass(frozen=True)
class StorageOptions:
    """How the MCAP files are written (a ``--storage-preset-profile`` of the Jazzy plugin)."""

    compress: bool = False
    zstd_level: int = 3        # zstandard's default level
    chunk_size: int = DEFAULT_CHUNK_SIZE
    chunked: bool = True


#: rosbag2_storage_mcap's presets: zstd_fast = zstd 'Fastest' (level 1); zstd_small = 'Slowest'
#: (level 19) in 4 MiB chunks; fastwrite = no chunks (nothing to recover after a SIGKILL).
STORAGE_PRESETS = {
    'none': StorageOptions(),
    'zstd_fast': StorageOptions(compress=True, zstd_level=1),
    'zstd_small': StorageOptions(compress=True, zstd_level=19, chunk_size=4 * 1024 * 1024),
    'fastwrite': StorageOptions(chunked=False),
}


class _LeveledZstd:
    """``zstandard`` as the mcap writer calls it (``compress(data)``), at a chosen level."""

    def __init__(self, level: int):
        self._compressor = zstandard.ZstdCompressor(level=level)

    def compress(self, data: bytes) -> bytes:
        return self._compressor.compress(data)


@contextlib.contextmanager
def _zstd_level(level: int):
    """The mcap library compresses chunks with ``zstandard.compress`` at its default level and
    takes no level: while one of our writers may close a chunk, its module sees ``_LeveledZstd``."""
    module = mcap.writer.zstandard
    mcap.writer.zstandard = _LeveledZstd(level)
    try:
        yield
    finally:
        mcap.writer.zstandard = module



def _yaml() -> YAML:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    return yaml


def qos_to_yaml(qos: Union[Sequence[Qos], str]) -> str:
    """Offered QoS profiles as the YAML string rosbag2 stores in channel metadata."""
    if isinstance(qos, str):
        return qos
    stream = StringIO()
    _yaml().dump(dump_qos_v9(list(qos)), stream)
    return stream.getvalue().strip() if qos else ''


class _Topic(NamedTuple):
    name: str
    msgtype: str
    msgdef: str
    encoding: str
    digest: str
    qos_yaml: str


class _File:
    """One open MCAP file of the bag."""

    def __init__(self, path: Path, options: StorageOptions):
        self.path = path
        self.stream = path.open('xb')
        self.options = options
        self.writer = McapFileWriter(self.stream, chunk_size=options.chunk_size, use_chunking=options.chunked,
                                     compression=CompressionType.ZSTD if options.compress else CompressionType.NONE)
        self.writer.start(profile='ros2', library='nmr_msgs_util')
        self.schemas: Dict[str, int] = {}
        self.channels: Dict[str, int] = {}
        self.count = 0
        self.start_ns: Optional[int] = None
        self.end_ns = 0
        self._seen_tell = 0
        self._pending = 0

    def channel(self, topic: _Topic) -> int:
        cid = self.channels.get(topic.name)
        if cid is None:
            sid = self.schemas.get(topic.msgtype)
            if sid is None:
                sid = self.writer.register_schema(topic.msgtype, topic.encoding, topic.msgdef.encode())
                self.schemas[topic.msgtype] = sid
            cid = self.writer.register_channel(topic.name, 'cdr', sid,
                                               {'offered_qos_profiles': topic.qos_yaml,
                                                'topic_type_hash': topic.digest})
            self.channels[topic.name] = cid
        return cid

    def _compressing(self):
        return _zstd_level(self.options.zstd_level) if self.options.compress else contextlib.nullcontext()

    def write(self, topic: _Topic, timestamp_ns: int, data: bytes) -> None:
        with self._compressing():
            self.writer.add_message(self.channel(topic), log_time=timestamp_ns, data=bytes(data),
                                    publish_time=timestamp_ns, sequence=self.count)
        self.count += 1
        self.start_ns = timestamp_ns if self.start_ns is None else min(self.start_ns, timestamp_ns)
        self.end_ns = max(self.end_ns, timestamp_ns)
        tell = self.stream.tell()
        if tell != self._seen_tell:  # a chunk went to disk
            self._seen_tell, self._pending = tell, 0
        self._pending += len(data) + RECORD_OVERHEAD

    def size(self) -> int:
        """Bytes on disk plus (uncompressed) bytes still in the open chunk."""
        return self._seen_tell + self._pending

    def close(self, serialized_metadata: str) -> None:
        """Finish the file with the ``rosbag2`` metadata record Jazzy's plugin writes."""
        with self._compressing():
            self.writer.add_metadata('rosbag2', {'serialized_metadata': serialized_metadata,
                                                 'ROS_DISTRO': ROS_DISTRO})
            self.writer.finish()
        self.stream.close()


class SplitBagWriter:
    """A rosbag2 MCAP bag directory at ``path``, split by size and/or duration.

    ``max_bytes`` (0: no limit): start a new file before one grows past this
    many bytes; ``max_duration_s`` (0: no limit): start a new file when a
    message's log time is this far past the file's first message. Topics are
    declared once (``add_topic``) and repeated in every file. ``storage``
    (e.g. a ``STORAGE_PRESETS`` entry) overrides ``compress`` and ``chunk_size``.
    """

    def __init__(self, path: Path | str, compress: bool = False, max_bytes: int = 0,
                 max_duration_s: float = 0.0, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 storage: Optional[StorageOptions] = None):
        self.path = Path(path)
        if max_bytes < 0 or max_duration_s < 0:
            raise BagError('split limits must be >= 0')
        if self.path.exists():
            raise BagError(f'{self.path} exists already; choose a new output directory')
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f'cannot create {self.path}: {exc.strerror}') from None
        self._storage = storage or StorageOptions(compress=compress, chunk_size=int(chunk_size))
        self._max_bytes = int(max_bytes)
        self._max_duration_ns = int(max_duration_s * NS_PER_S)
        self._last_ns: Optional[int] = None
        self._topics: Dict[str, _Topic] = {}
        self._closed_files: List[dict] = []
        self.counts: Dict[str, int] = {}
        self.files: List[Path] = []
        self._file: Optional[_File] = None
        self._open_next()

    def _open_next(self) -> None:
        path = self.path / f'{self.path.name}_{len(self.files)}.mcap'
        self._file = _File(path, self._storage)
        self.files.append(path)
        for topic in self._topics.values():
            self._file.channel(topic)

    def add_topic(self, topic: str, msgtype: str, qos: Union[Sequence[Qos], str] = (),
                  msgdef: Optional[str] = None, encoding: str = 'ros2msg') -> None:
        """Declare a topic; ``msgdef`` defaults to the Jazzy typestore's definition."""
        if topic in self._topics:
            return
        digest = ''
        if msgdef is None:
            if msgtype not in TYPESTORE.fielddefs:
                raise BagError(f'{topic}: message type {msgtype} is unknown to the Jazzy typestore')
            msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
            digest = TYPESTORE.hash_rihs01(msgtype)
        self._topics[topic] = _Topic(topic, msgtype, msgdef, encoding, digest, qos_to_yaml(qos))
        self.counts[topic] = 0
        self._file.channel(self._topics[topic])

    def _must_split(self, timestamp_ns: int, size: int) -> bool:
        f = self._file
        if f.count == 0:
            return False
        if self._max_bytes and f.size() + size + RECORD_OVERHEAD > self._max_bytes:
            return True
        return bool(self._max_duration_ns and timestamp_ns - f.start_ns >= self._max_duration_ns)

    @property
    def last_ns(self) -> Optional[int]:
        """Log time of the newest message written (None before the first)."""
        return self._last_ns

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append a message; log times must not decrease (``mcap doctor --strict-message-order``)."""
        if self._file is None:
            raise BagError(f'{self.path}: bag is closed')
        timestamp_ns = int(timestamp_ns)
        if self._last_ns is not None and timestamp_ns < self._last_ns:
            raise BagError(f'{self.path}: {topic} at log time {timestamp_ns} ns is before the previous '
                           f'message ({self._last_ns} ns): a bag is written in log-time order')
        self._last_ns = timestamp_ns
        if self._must_split(timestamp_ns, len(data)):
            self._finish_file()
            self._open_next()
        self._file.write(self._topics[topic], timestamp_ns, data)
        self.counts[topic] += 1

    def _finish_file(self) -> None:
        f, self._file = self._file, None
        self._closed_files.append({
            'path': f.path.name,
            'starting_time': {'nanoseconds_since_epoch': f.start_ns or 0},
            'duration': {'nanoseconds': max(0, f.end_ns - (f.start_ns or 0))},
            'message_count': f.count,
        })
        f.close(self._metadata_yaml())  # the bag as far as it is written, as Jazzy's writer does

    def close(self) -> None:
        if self._file is None:
            return
        self._finish_file()
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(self._metadata_yaml(), 'utf8')
        tmp.replace(self.path / 'metadata.yaml')

    def _metadata_yaml(self) -> str:
        """metadata.yaml (version 9) of the files closed so far."""
        starts = [f['starting_time']['nanoseconds_since_epoch'] for f in self._closed_files if f['message_count']]
        ends = [f['starting_time']['nanoseconds_since_epoch'] + f['duration']['nanoseconds']
                for f in self._closed_files if f['message_count']]
        start = min(starts) if starts else 0
        safe_yaml = _yaml()  # ruamel, typ='safe'
        metadata = {'rosbag2_bagfile_information': {
            'version': 9,
            'storage_identifier': 'mcap',
            'relative_file_paths': [f['path'] for f in self._closed_files],
            'duration': {'nanoseconds': (max(ends) - start) if ends else 0},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(self.counts.values()),
            'topics_with_message_count': [
                {'topic_metadata': {'name': t.name, 'type': t.msgtype, 'serialization_format': 'cdr',
                                    'offered_qos_profiles': safe_yaml.load(t.qos_yaml) if t.qos_yaml else [],
                                    'type_description_hash': t.digest},
                 'message_count': self.counts[t.name]}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'files': self._closed_files,
            'custom_data': None,
            'ros_distro': ROS_DISTRO,
        }}
        text = StringIO()
        safe_yaml.dump(metadata, text)
        return text.getvalue()


class MessageCache:
    """``ros2 bag record --max-cache-size``: hold messages in memory, write them in batches.

    Messages go to ``writer.write`` once ``max_bytes`` of data are held (and on
    ``flush``); 0 writes each message at once. What the cache holds is lost if
    the process is killed.
    """

    def __init__(self, writer: 'SplitBagWriter', max_bytes: int = 0):
        if max_bytes < 0:
            raise BagError('max cache size must be >= 0')
        self.writer, self.max_bytes = writer, int(max_bytes)
        self._held: List[tuple] = []
        self._bytes = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        if not self.max_bytes:
            self.writer.write(topic, timestamp_ns, data)
            return
        self._held.append((topic, timestamp_ns, bytes(data)))
        self._bytes += len(data)
        if self._bytes >= self.max_bytes:
            self.flush()

    @property
    def held(self) -> int:
        return len(self._held)

    def flush(self) -> None:
        held, self._held, self._bytes = self._held, [], 0
        for item in held:
            self.writer.write(*item)


class RawMessage(NamedTuple):
    topic: str
    msgtype: str
    timestamp_ns: int
    data: bytes


class TopicInfo(NamedTuple):
    topic: str
    msgtype: str
    count: int
    qos: List[Qos]


def _bag_error(path, exc: Exception) -> BagError:
    detail = ' '.join(str(exc).split())  # one line, even for multi-line YAML errors
    return BagError(f'{path}: not a readable rosbag2 bag ({type(exc).__name__}: {detail})')


def bag_topics(path: Path | str) -> Dict[str, TopicInfo]:
    """Topics of a bag with type, message count and the recorded publishers' QoS."""
    try:
        with Reader(Path(path)) as reader:
            return {c.topic: TopicInfo(c.topic, c.msgtype, c.msgcount,
                                       list(getattr(c.ext, 'offered_qos_profiles', []) or []))
                    for c in reader.connections}
    except Exception as exc:  # rosbags raises several unrelated types for bad input
        raise _bag_error(path, exc) from None


def bag_time_range(path: Path | str) -> tuple:
    """(start_ns, end_ns) log times of a bag from its metadata."""
    try:
        with Reader(Path(path)) as reader:
            return reader.start_time, reader.end_time
    except Exception as exc:
        raise _bag_error(path, exc) from None


def iter_raw(path: Path | str, topics: Optional[Iterable[str]] = None,
             start_ns: Optional[int] = None) -> Iterator[RawMessage]:
    """Raw CDR messages in log-time order, streamed (rosbags reads chunk by chunk)."""
    wanted = None if topics is None else set(topics)
    try:
        with Reader(Path(path)) as reader:
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
            if not connections:
                return
            for conn, timestamp, raw in reader.messages(connections=connections, start=start_ns):
                yield RawMessage(conn.topic, conn.msgtype, timestamp, bytes(raw))
    except BagError:
        raise
    except Exception as exc:
        raise _bag_error(path, exc) from None
