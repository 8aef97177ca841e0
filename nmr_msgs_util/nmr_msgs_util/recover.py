"""``ros2 run nmr_msgs_util recover IN [-o OUT]``: salvage a truncated or corrupt MCAP bag.

IN is a bag directory (its ``.mcap`` files, in metadata order when the
metadata is readable, else by name) or one ``.mcap`` file, e.g. of a
recorder killed before it closed the bag. The files are read front to back,
record by record, never whole: every message of every complete chunk whose
CRC is valid is kept (a chunk with a bad CRC is skipped, reading goes on);
reading a file stops at its first truncated or unreadable record. Schemas
and QoS come from the file itself, so types unknown to this machine survive.
The result is a new, valid rosbag2 MCAP bag directory OUT; the messages kept
per topic are printed (``--json`` for a machine-readable summary).
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Tuple

from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from nmr_msgs_util.bag_io import BagError
from nmr_msgs_util.errors import NmrError, one_line
from nmr_msgs_util.mcap_bag import SplitBagWriter

RECORD_SIZE_LIMIT = 1 << 28  # a longer record is a corrupt length field, not data


@dataclass
class FileReport:
    path: str
    messages: int = 0
    chunks: int = 0
    bad_chunks: int = 0
    complete: bool = False
    stopped: str = ''


@dataclass
class RecoveryReport:
    output: str
    kept: Dict[str, int] = field(default_factory=dict)
    files: List[FileReport] = field(default_factory=list)

    @property
    def total(self) -> int:
        return sum(self.kept.values())

    def as_dict(self) -> dict:
        return {'output': self.output, 'messages': self.total, 'kept_per_topic': self.kept,
                'files': [vars(f) for f in self.files]}


def mcap_files(source: Path) -> List[Path]:
    """The MCAP files of a bag directory (metadata order if readable) or the file itself."""
    if not source.exists():
        raise NmrError(f'{source}: no such file or directory')
    if source.is_file():
        return [source]
    listed: List[Path] = []
    meta = source / 'metadata.yaml'
    if meta.is_file():
        try:
            from ruamel.yaml import YAML
            info = YAML(typ='safe').load(meta.read_text())['rosbag2_bagfile_information']
            listed = [source / p for p in info.get('relative_file_paths', []) if (source / p).is_file()]
        except Exception:  # a corrupt metadata.yaml is what we are here for: fall back to the files
            listed = []
    if not listed:
        def index(p: Path):
            m = re.search(r'_(\d+)\.mcap$', p.name)
            return (int(m.group(1)) if m else -1, p.name)
        listed = sorted(source.glob('*.mcap'), key=index)
    if not listed:
        raise NmrError(f'{source}: no .mcap files (not an MCAP bag)')
    return listed


def _records(path: Path, report: FileReport) -> Iterator[object]:
    """Schema, Channel and Message records of complete, valid chunks (and unchunked ones)."""
    with path.open('rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=False,
                              record_size_limit=RECORD_SIZE_LIMIT)
        records = reader.records
        try:
            for record in records:
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception:  # bad CRC or undecodable content: skip this chunk only
                        report.bad_chunks += 1
                        continue
                    report.chunks += 1
                    yield from inner
                else:
                    yield record
            report.complete = True
        except Exception as exc:  # truncated or corrupt beyond this point
            report.stopped = f'{type(exc).__name__} at byte {stream.tell()} of {path.stat().st_size}'


def recover(source: Path | str, output: Path | str) -> RecoveryReport:
    """Copy every salvageable message of ``source`` into the new bag ``output``."""
    files = mcap_files(Path(source))
    writer: Optional[SplitBagWriter] = None
    result = RecoveryReport(str(output))
    try:
        for path in files:
            report = FileReport(str(path))
            result.files.append(report)
            schemas: Dict[int, Schema] = {}
            channels: Dict[int, Tuple[str, str]] = {}
            for record in _records(path, report):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    schema = schemas.get(record.schema_id)
                    if schema is None or record.message_encoding != 'cdr':
                        continue
                    channels[record.id] = (record.topic, schema.name)
                    if writer is None:
                        writer = SplitBagWriter(output)
                    writer.add_topic(record.topic, schema.name,
                                     record.metadata.get('offered_qos_profiles', ''),
                                     msgdef=schema.data.decode('utf-8', 'replace'),
                                     encoding=schema.encoding or 'ros2msg')
                elif isinstance(record, Message):
                    found = channels.get(record.channel_id)
                    if found is None:
                        continue
                    writer.write(found[0], record.log_time, record.data)
                    report.messages += 1
                    result.kept[found[0]] = result.kept.get(found[0], 0) + 1
    finally:
        if writer is not None:
            writer.close()
    if writer is None or not result.total:
        stops = '; '.join(f'{Path(f.path).name}: {f.stopped or "no messages"}' for f in result.files)
        if writer is not None:
            import shutil
            shutil.rmtree(writer.path, ignore_errors=True)
        raise NmrError(f'{source}: nothing to recover, no complete chunk ({stops})')
    return result


def main(args: Optional[List[str]] = None) -> int:
    argv = list(sys.argv if args is None else args)
    parser = argparse.ArgumentParser(prog='recover', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('input', help='truncated or corrupt bag directory or .mcap file')
    parser.add_argument('-o', '--output', help='new bag directory (default: <input>_recovered)')
    parser.add_argument('--json', action='store_true', help='print the summary as JSON')
    opts = parser.parse_args(argv[1:])
    source = Path(opts.input)
    output = Path(opts.output) if opts.output else source.parent / f'{source.name.removesuffix(".mcap")}_recovered'
    try:
        if output.exists():
            raise BagError(f'{output} exists already; choose a new output directory')
        result = recover(source, output)
    except NmrError as exc:
        print(f'error: {one_line(exc)}', file=sys.stderr)
        return 2
    if opts.json:
        print(json.dumps(result.as_dict(), indent=2))
    else:
        for f in result.files:
            state = 'complete' if f.complete else f'truncated/corrupt: {f.stopped}'
            print(f'{f.path}: {f.messages} messages from {f.chunks} chunks'
                  + (f', {f.bad_chunks} bad chunks skipped' if f.bad_chunks else '') + f' ({state})')
        for topic, n in sorted(result.kept.items()):
            print(f'  {topic}: {n}')
        print(f'recovered {result.total} messages into {output}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
