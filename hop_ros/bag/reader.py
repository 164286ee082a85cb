"""Reading bags: a rosbag2 directory (or one ``.mcap`` file) back into messages.

Complete files are read through the ``mcap`` library's indexed reader, in log-time order. A file
without its footer (the recorder was killed) is refused with a :class:`BagError` that says how
much of it is readable, unless ``allow_truncated=True``: then its readable prefix (every chunk
that was completely written) is streamed, which is also what ``bag recover`` does.
Decoding uses ``mcap-ros2-support`` with the schema stored in the file.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import InvalidMagic
from mcap.reader import SeekingReader
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import MAGIC_SIZE, StreamReader
from mcap_ros2.decoder import DecoderFactory

from hop_ros.bag import metadata as md
from hop_ros.bag.errors import BagError

MCAP_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_RECORD = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc


class Decoder:
    """Decodes CDR bytes with the ros2msg schema that came with them (cached per schema)."""

    def __init__(self) -> None:
        self._by_schema: dict[tuple[str, bytes], Any] = {}

    def decode(self, schema: Schema, data: bytes) -> Any:
        key = (schema.name, schema.data)
        fn = self._by_schema.get(key)
        if fn is None:
            # The factory caches by schema id, which repeats across files: key by content.
            fn = DecoderFactory().decoder_for('cdr', schema)
            if fn is None:
                raise BagError(f'schema {schema.name!r}: encoding {schema.encoding!r} '
                               'cannot be decoded (expected ros2msg)')
            self._by_schema[key] = fn
        return fn(data)


@dataclass(slots=True)
class BagMessage:
    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    schema: Schema = field(repr=False)
    _decoder: Decoder = field(repr=False)

    def decode(self) -> Any:
        """The message as an object with the type's fields (mcap-ros2-support's dynamic type)."""
        return self._decoder.decode(self.schema, self.data)


@dataclass
class FileCheck:
    """What a quick look at a file's two ends says."""

    path: Path
    complete: bool          # has the footer and trailing magic
    problem: str = ''       # why it is not complete ('' if it is)


def check_file(path: str | os.PathLike) -> FileCheck:
    """Cheap health check: leading magic, trailing footer + magic. Raises BagError if not MCAP."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with open(path, 'rb') as fh:
            head = fh.read(MAGIC_SIZE)
            if size >= 2 * MAGIC_SIZE + _FOOTER_RECORD:
                fh.seek(size - MAGIC_SIZE - _FOOTER_RECORD)
                tail = fh.read(MAGIC_SIZE + _FOOTER_RECORD)
            else:
                tail = b''
    except FileNotFoundError:
        raise BagError(f'{path}: no such file') from None
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    if size == 0:
        raise BagError(f'{path}: empty file (0 bytes), not an MCAP file')
    if head != MCAP_MAGIC[:len(head)] or len(head) < MAGIC_SIZE:
        if head == MCAP_MAGIC[:len(head)]:
            raise BagError(f'{path}: truncated to {size} bytes, shorter than the MCAP magic')
        raise BagError(f'{path}: not an MCAP file (bad magic bytes {head[:8]!r})')
    if tail.endswith(MCAP_MAGIC) and tail[0] == 0x02:  # Footer opcode
        return FileCheck(path, True)
    return FileCheck(path, False, f'truncated: no MCAP footer at the end of its {size} bytes '
                                  '(was the recorder killed?)')


@dataclass
class PrefixScan:
    """Streams the readable prefix of a possibly damaged file, chunk by chunk."""

    path: Path
    problem: str = ''
    good_bytes: int = 0
    message_count: int = 0
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)

    def records(self) -> Iterator[tuple[Schema, Channel, Message]]:
        """(schema, channel, message) up to the first incomplete or corrupt record."""
        with open(self.path, 'rb') as fh:
            reader = StreamReader(fh, validate_crcs=True)
            records = reader.records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    return
                except InvalidMagic:
                    self.problem = 'not an MCAP file (bad magic)' if self.good_bytes == 0 \
                        else 'bad trailing magic'
                    return
                except Exception as exc:  # noqa: BLE001 - any decode failure ends the prefix
                    self.problem = (f'unreadable after byte {self.good_bytes} '
                                    f'({_describe(exc)})')
                    return
                self.good_bytes = fh.tell()
                if isinstance(record, Schema):
                    self.schemas[record.id] = record
                elif isinstance(record, Channel):
                    self.channels[record.id] = record
                elif isinstance(record, Message):
                    channel = self.channels.get(record.channel_id)
                    schema = self.schemas.get(channel.schema_id) if channel else None
                    if channel is None or schema is None:
                        self.problem = (f'message on unknown channel {record.channel_id} '
                                        f'near byte {self.good_bytes}')
                        return
                    self.message_count += 1
                    yield schema, channel, record
                elif isinstance(record, Footer):
                    return


def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    name = type(exc).__name__
    if name == 'EndOfFile' or (name == 'error' and 'unpack requires' in str(exc)):
        return 'file ends in the middle of a record'
    return f'{name}: {text[0]}' if text else name


def bag_files(path: str | os.PathLike) -> tuple[Path, list[Path], md.BagMetadata | None]:
    """(bag dir, its .mcap files in order, its metadata if any) for a bag dir or one .mcap file."""
    path = Path(path)
    if path.is_file():
        return path.parent, [path], None
    if not path.exists():
        raise BagError(f'{path}: no such bag directory or .mcap file')
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory or .mcap file')
    meta = md.read_metadata(path) if (path / md.METADATA_FILE).exists() else None
    if meta is not None and meta.files:
        if meta.storage_identifier != 'mcap':
            raise BagError(f'{path / md.METADATA_FILE}: storage {meta.storage_identifier!r} '
                           'is not supported (expected mcap)')
        files = [path / f.path for f in meta.files]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise BagError(f'{missing[0]}: listed in {path / md.METADATA_FILE} but missing')
        return path, files, meta
    files = sorted(path.glob('*.mcap'), key=natural_key)
    if not files:
        raise BagError(f'{path}: no .mcap files and no usable {md.METADATA_FILE}')
    return path, files, meta


def natural_key(p: Path) -> tuple:
    stem = p.name.removesuffix('.mcap')
    head, _, tail = stem.rpartition('_')
    return (head, int(tail)) if tail.isdigit() else (stem, -1)


def _messages_of_complete_file(path: Path, topics: list[str] | None,
                               decoder: Decoder) -> Iterator[BagMessage]:
    with open(path, 'rb') as fh:
        try:
            reader = SeekingReader(fh, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(topics=topics):
                yield BagMessage(channel.topic, schema.name if schema else '', message.data,
                                 message.log_time, message.publish_time, schema, decoder)
        except BagError:
            raise
        except Exception as exc:  # noqa: BLE001 - a damaged index or chunk is a user error
            raise BagError(f'{path}: damaged ({_describe(exc)}); '
                           f'try "hop-ros bag recover {path.parent}"') from None


def read_bag(path: str | os.PathLike, topics: Iterable[str] | None = None, *,
             allow_truncated: bool = False) -> Iterator[BagMessage]:
    """Messages of a bag (dir or .mcap), file after file, in log-time order within each file.

    Every file is checked before the first message is yielded, so a bad bag fails up front.
    """
    bag_dir, files, _ = bag_files(path)
    topic_list = None if topics is None else list(topics)
    checks = [check_file(f) for f in files]
    if not allow_truncated:
        for check in checks:
            if not check.complete:
                scan = PrefixScan(check.path)
                for _ in scan.records():
                    pass
                raise BagError(
                    f'{check.path}: {check.problem}; the first {scan.message_count} messages '
                    f'({scan.good_bytes} bytes) are readable: run "hop-ros bag recover {bag_dir}"')
    return _iter_files(checks, topic_list)


def _iter_files(checks: list[FileCheck], topics: list[str] | None) -> Iterator[BagMessage]:
    decoder = Decoder()
    for check in checks:
        if check.complete:
            yield from _messages_of_complete_file(check.path, topics, decoder)
            continue
        for schema, channel, message in PrefixScan(check.path).records():
            if topics is None or channel.topic in topics:
                yield BagMessage(channel.topic, schema.name, message.data, message.log_time,
                                 message.publish_time, schema, decoder)


@dataclass
class TopicSpec:
    """A topic as a player needs it: type, recorded QoS offers."""

    name: str
    type_name: str
    offered_qos_profiles: list[dict]
    message_count: int


def bag_topics(path: str | os.PathLike, *, allow_truncated: bool = False) -> list[TopicSpec]:
    """Topics of a bag: from metadata.yaml when present, else from the files' channels."""
    bag_dir, files, meta = bag_files(path)
    if meta is not None and meta.topics:
        return [TopicSpec(t.name, t.type, t.offered_qos_profiles, t.message_count)
                for t in meta.topics]
    specs: dict[str, TopicSpec] = {}
    for f in files:
        check = check_file(f)
        if check.complete:
            with open(f, 'rb') as fh:
                try:
                    summary = SeekingReader(fh).get_summary()
                except Exception as exc:  # noqa: BLE001
                    raise BagError(f'{f}: damaged summary ({_describe(exc)})') from None
            if summary is None:
                continue
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            channels = [(summary.schemas.get(c.schema_id), c, counts.get(c.id, 0))
                        for c in summary.channels.values()]
        elif allow_truncated:
            scan = PrefixScan(f)
            per: dict[int, int] = {}
            for _, channel, _ in scan.records():
                per[channel.id] = per.get(channel.id, 0) + 1
            channels = [(scan.schemas.get(c.schema_id), c, per.get(c.id, 0))
                        for c in scan.channels.values()]
        else:
            raise BagError(f'{f}: {check.problem}; run "hop-ros bag recover {bag_dir}"')
        for schema, channel, count in channels:
            spec = specs.get(channel.topic)
            if spec is None:
                spec = specs[channel.topic] = TopicSpec(
                    channel.topic, schema.name if schema else '',
                    md.parse_qos_yaml(channel.metadata.get('offered_qos_profiles', '')), 0)
            spec.message_count += count
    return list(specs.values())
