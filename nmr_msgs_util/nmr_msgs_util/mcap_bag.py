"""rosbag2 MCAP bags split into several files, and raw streaming access (no rclpy).

``SplitBagWriter`` writes what ``ros2 bag record -s mcap --max-bag-size /
--max-bag-duration`` writes: one directory with ``metadata.yaml`` listing
``<name>_0.mcap``, ``<name>_1.mcap``, ... (relative paths), each file a
complete MCAP file with its own schemas and channels (``ros2msg`` schemas,
``cdr`` messages, the publishers' QoS in the channel metadata). It is the
suite's one bag writer, split or not.
rosbags' ``Writer`` cannot split, so the files are written with the ``mcap``
library and the metadata here (same layout rosbags writes, version 9).

Chunks are small (``chunk_size``) so that a writer killed before ``close``
loses little: ``recover`` keeps every message of the complete chunks.

``iter_raw`` streams a bag's messages as raw CDR in log-time order (one chunk
at a time, bounded memory) with each topic's type and recorded QoS.
"""
from __future__ import annotations

from io import StringIO
from pathlib import Path
from typing import Dict, Iterable, Iterator, List, NamedTuple, Optional, Sequence, Union

from mcap.writer import CompressionType, Writer as McapFileWriter
from rosbags.interfaces import Qos
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from nmr_msgs_util.bag_io import TYPESTORE, BagError
from nmr_msgs_util.conversions import NS_PER_S

DEFAULT_CHUNK_SIZE = 256 * 1024
RECORD_OVERHEAD = 31 + 16  # bytes of an MCAP Message record besides its data, plus its index entry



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

    def __init__(self, path: Path, compress: bool, chunk_size: int):
        self.path = path
        self.stream = path.open('xb')
        self.writer = McapFileWriter(self.stream, chunk_size=chunk_size,
                                     compression=CompressionType.ZSTD if compress else CompressionType.NONE)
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
                                               {'offered_qos_profiles': topic.qos_yaml})
            self.channels[topic.name] = cid
        return cid

    def write(self, topic: _Topic, timestamp_ns: int, data: bytes) -> None:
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

    def close(self) -> None:
        self.writer.finish()
        self.stream.close()


class SplitBagWriter:
    """A rosbag2 MCAP bag directory at ``path``, split by size and/or duration.

    ``max_bytes`` (0: no limit): start a new file before one grows past this
    many bytes; ``max_duration_s`` (0: no limit): start a new file when a
    message's log time is this far past the file's first message. Topics are
    declared once (``add_topic``) and repeated in every file.
    """

    def __init__(self, path: Path | str, compress: bool = False, max_bytes: int = 0,
                 max_duration_s: float = 0.0, chunk_size: int = DEFAULT_CHUNK_SIZE):
        self.path = Path(path)
        if max_bytes < 0 or max_duration_s < 0:
            raise BagError('split limits must be >= 0')
        if self.path.exists():
            raise BagError(f'{self.path} exists already; choose a new output directory')
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f'cannot create {self.path}: {exc.strerror}') from None
        self._compress = compress
        self._max_bytes = int(max_bytes)
        self._max_duration_ns = int(max_duration_s * NS_PER_S)
        self._chunk_size = int(chunk_size)
        self._topics: Dict[str, _Topic] = {}
        self._closed_files: List[dict] = []
        self.counts: Dict[str, int] = {}
        self.files: List[Path] = []
        self._file: Optional[_File] = None
        self._open_next()

    def _open_next(self) -> None:
        path = self.path / f'{self.path.name}_{len(self.files)}.mcap'
        self._file = _File(path, self._compress, self._chunk_size)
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

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        if self._file is None:
            raise BagError(f'{self.path}: bag is closed')
        if self._must_split(int(timestamp_ns), len(data)):
            self._finish_file()
            self._open_next()
        self._file.write(self._topics[topic], int(timestamp_ns), data)
        self.counts[topic] += 1

    def _finish_file(self) -> None:
        f, self._file = self._file, None
        f.close()
        self._closed_files.append({
            'path': f.path.name,
            'starting_time': {'nanoseconds_since_epoch': f.start_ns or 0},
            'duration': {'nanoseconds': max(0, f.end_ns - (f.start_ns or 0))},
            'message_count': f.count,
        })

    def close(self) -> None:
        if self._file is None:
            return
        self._finish_file()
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
            'ros_distro': 'jazzy',
        }}
        text = StringIO()
        safe_yaml.dump(metadata, text)
        tmp = self.path / 'metadata.yaml.tmp'
        tmp.write_text(text.getvalue(), 'utf8')
        tmp.replace(self.path / 'metadata.yaml')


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
