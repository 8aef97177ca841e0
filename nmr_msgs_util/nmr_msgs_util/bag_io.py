"""rosbag2-compatible MCAP bags read back deserialised (no rclpy); writing: ``mcap_bag``.

A bag is a directory with ``metadata.yaml`` and one or more ``.mcap`` files (schema
encoding ``ros2msg``, message encoding ``cdr``), as ``ros2 bag record -s mcap``
writes it; rosbags, mcap_ros2, Foxglove and ``ros2 bag`` read it. Message
types come from the rosbags Jazzy typestore, so no ROS install is needed to
read or write. Nothing from a bag is ever evaluated or unpickled: messages are
decoded by the CDR schema only.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Iterator, NamedTuple, Optional

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from nmr_msgs_util.errors import NmrError, one_line

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


class BagError(NmrError, RuntimeError):
    """A bag that cannot be opened, read or written (one-line message)."""

    def __init__(self, message: str):
        super().__init__(one_line(message))  # e.g. YAML errors span lines


class BagMessage(NamedTuple):
    topic: str
    msgtype: str
    timestamp_ns: int
    message: object


def read_messages(path: Path | str, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
    """Every message of the bag in log-time order, decoded with the Jazzy typestore."""
    wanted = None if topics is None else set(topics)
    try:
        with Reader(Path(path)) as reader:
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for conn, timestamp, raw in reader.messages(connections=connections):
                yield BagMessage(conn.topic, conn.msgtype, timestamp,
                                 TYPESTORE.deserialize_cdr(raw, conn.msgtype))
    except BagError:
        raise
    except Exception as exc:  # rosbags raises several unrelated types for bad input
        raise BagError(f'{path}: not a readable rosbag2 bag ({type(exc).__name__}: {exc})') from None


