"""Reading bags: a rosbag2 directory (or one ``.mcap`` file) back into messages.

The files are the truth: a topic's type is the schema stored with its messages, its counts
are the files' own; ``metadata.yaml`` adds the recorded QoS offers and the distro, and where it
disagrees with the files (or cannot be read) that is a warning, never a reason to refuse the
data. Complete files are read through the ``mcap`` library's indexed reader, in log-time
order. A file without its footer (the recorder was killed) is refused with a
:class:`BagError` that says how much of it is readable, unless ``allow_truncated=True``: then
its readable part is streamed (:class:`~hop_ros.bag.scan.FileScan`). A damaged chunk is an
error too, unless ``skip_damaged`` is given: then the intact chunks are read and the callback
gets one line per damaged file. Decoding uses ``mcap-ros2-support`` with the stored schema.
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from hop_ros.bag import metadata as md
from hop_ros.bag.errors import BagError
from hop_ros.bag.scan import (FileCheck, FileScan, check_file, describe_error, read_summary,
                              summary_topics, verify_chunks)

Warn = Callable[[str], None]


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


# --- the bag's files ---------------------------------------------------------------------------

@dataclass
class BagLayout:
    """A bag as found on disk: its directory, files in order, metadata if readable."""

    dir: Path
    files: list[Path]
    meta: md.BagMetadata | None
    warnings: list[str] = field(default_factory=list)
    distro: str = ''


def file_metadata(path: Path) -> md.BagMetadata | None:
    """The last ``rosbag2`` metadata record of a complete file (None if it has none)."""
    try:
        with open(path, 'rb') as fh:
            records = [m for m in SeekingReader(fh).iter_metadata()
                       if m.name == md.ROSBAG2_RECORD]
    except Exception:  # noqa: BLE001 - no usable record is not an error of the bag
        return None
    for record in reversed(records):
        try:
            return md.read_rosbag2_record(record.metadata, str(path))
        except BagError:
            continue
    return None


def bag_files(path: str | os.PathLike) -> BagLayout:
    """The layout of a bag dir or one .mcap file. A metadata.yaml that cannot be read is a
    warning (the files' own summaries stand in for it); files it lists must exist."""
    path = Path(path)
    if path.is_file():
        return _with_distro(BagLayout(path.parent, [path], None))
    if not path.exists():
        raise BagError(f'{path}: no such bag directory or .mcap file')
    if not path.is_dir():
        raise BagError(f'{path}: not a bag directory or .mcap file')
    meta = None
    warnings = []
    if (path / md.METADATA_FILE).exists():
        try:
            meta = md.read_metadata(path)
        except BagError as exc:
            warnings.append(f'{exc}; using the files\' own summary instead')
    if meta is not None and meta.files:
        if meta.storage_identifier != 'mcap':
            raise BagError(f'{path / md.METADATA_FILE}: storage {meta.storage_identifier!r} '
                           'is not supported (expected mcap)')
        files = [path / f.path for f in meta.files]
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise BagError(f'{missing[0]}: listed in {path / md.METADATA_FILE} but missing')
        return BagLayout(path, files, meta, warnings, meta.ros_distro)
    files = sorted(path.glob('*.mcap'), key=natural_key)
    if not files:
        raise BagError(f'{path}: no .mcap files and no usable {md.METADATA_FILE}')
    return _with_distro(BagLayout(path, files, meta, warnings))


def _with_distro(layout: BagLayout) -> BagLayout:
    record = file_metadata(layout.files[0]) if check_file(layout.files[0]).complete else None
    layout.distro = record.ros_distro if record is not None else ''
    return layout


def natural_key(p: Path) -> tuple:
    stem = p.name.removesuffix('.mcap')
    head, _, tail = stem.rpartition('_')
    return (head, int(tail)) if tail.isdigit() else (stem, -1)


# --- messages ------------------------------------------------------------------------------------

def read_bag(path: str | os.PathLike, topics: Iterable[str] | None = None, *,
             allow_truncated: bool = False,
             skip_damaged: Warn | None = None) -> Iterator[BagMessage]:
    """Messages of a bag (dir or .mcap), file after file, in log-time order within each file.

    Every file is checked before the first message is yielded, so a bad bag fails up front.
    ``skip_damaged``: read past damaged chunks, reporting each damaged file to this callback
    in one line (default: a damaged chunk is a BagError naming it).
    """
    layout = bag_files(path)
    topic_list = None if topics is None else list(topics)
    checks = [check_file(f) for f in layout.files]
    if not allow_truncated:
        for check in checks:
            if not check.complete:
                scan = FileScan(check.path)
                for _ in scan.records():
                    pass
                raise BagError(
                    f'{check.path}: {check.problem}; {scan.message_count} messages '
                    f'({scan.good_bytes} bytes) are readable: run "hop-ros bag recover '
                    f'{layout.dir}"')
    return _iter_files(checks, topic_list, skip_damaged, layout.dir)


# rosbag2's player reorders within a read-ahead queue of this many messages (its default).
READ_AHEAD = 1000


def in_publish_order(messages: Iterable[BagMessage],
                     read_ahead: int = READ_AHEAD) -> Iterator[BagMessage]:
    """``messages`` (in log-time order) reordered by publish time within a window of
    ``read_ahead`` messages, as ``ros2 bag play --message-order sent`` does: a sample a
    recorder received late (by a repair after a late match) goes back before the newer ones it
    was logged after. Equal publish times keep their log order."""
    heap: list[tuple[int, int, BagMessage]] = []
    for seq, msg in enumerate(messages):
        heapq.heappush(heap, (msg.publish_time_ns, seq, msg))
        if len(heap) > read_ahead:
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]


def _iter_files(checks: list[FileCheck], topics: list[str] | None, skip_damaged: Warn | None,
                bag_dir: Path) -> Iterator[BagMessage]:
    decoder = Decoder()
    for check in checks:
        if check.complete:
            yield from _complete_file(check.path, topics, decoder, skip_damaged, bag_dir)
            continue
        scan = FileScan(check.path)
        for schema, channel, message in scan.records():
            if topics is None or channel.topic in topics:
                yield BagMessage(channel.topic, schema.name, message.data, message.log_time,
                                 message.publish_time, schema, decoder)
        if scan.summary_line() and skip_damaged is not None:
            skip_damaged(f'{check.path.name}: {scan.summary_line()}; skipped')


def _complete_file(path: Path, topics: list[str] | None, decoder: Decoder,
                   skip_damaged: Warn | None, bag_dir: Path) -> Iterator[BagMessage]:
    hint = f'try "hop-ros bag recover {bag_dir}"'
    with open(path, 'rb') as fh:
        reader = SeekingReader(fh, validate_crcs=True)
        try:
            summary = reader.get_summary()
        except Exception as exc:  # noqa: BLE001 - a damaged summary
            if skip_damaged is None:
                raise BagError(f'{path}: damaged summary ({describe_error(exc)}); '
                               f'{hint}') from None
            summary = None
        if summary is None or not summary.chunk_indexes:
            # No index to read by: the front-to-back scan keeps what is readable.
            yield from _scanned(path, topics, decoder, skip_damaged)
            return
        if skip_damaged is not None:
            damaged = verify_chunks(path, summary)
            if damaged:
                # iter_messages reads the chunks listed in this reader's summary (the object
                # get_summary() returned and keeps): without the damaged ones it reads every
                # intact chunk, still in log-time order.
                bad = {d.offset for d in damaged}
                summary.chunk_indexes[:] = [c for c in summary.chunk_indexes
                                            if c.chunk_start_offset not in bad]
                skip_damaged('; '.join(d.describe(path) for d in damaged)
                             + '; its messages are skipped')
        try:
            for schema, channel, message in reader.iter_messages(topics=topics):
                yield BagMessage(channel.topic, schema.name if schema else '', message.data,
                                 message.log_time, message.publish_time, schema, decoder)
        except Exception as exc:  # noqa: BLE001 - a damaged chunk is a user error
            damaged = verify_chunks(path, summary)
            where = damaged[0].describe(path, full=True) if damaged else \
                f'{path}: damaged ({describe_error(exc)})'
            raise BagError(f'{where}; {hint}') from None


def _scanned(path: Path, topics: list[str] | None, decoder: Decoder,
             skip_damaged: Warn | None) -> Iterator[BagMessage]:
    scan = FileScan(path)
    for schema, channel, message in scan.records():
        if topics is None or channel.topic in topics:
            yield BagMessage(channel.topic, schema.name, message.data, message.log_time,
                             message.publish_time, schema, decoder)
    if skip_damaged is not None and (scan.summary_line() or scan.problem):
        lost = '; '.join(x for x in (scan.problem, scan.summary_line()) if x)
        skip_damaged(f'{path.name}: {lost}; skipped')


# --- topics ------------------------------------------------------------------------------------

@dataclass
class TopicSpec:
    """A topic as a player needs it: type, recorded QoS offers."""

    name: str
    type_name: str
    offered_qos_profiles: list[dict]
    message_count: int


def file_topics(path: Path, allow_truncated: bool, bag_dir: Path) -> list[tuple[Any, Any, int]]:
    """(schema, channel, count) of one file: its summary, or its readable part if truncated."""
    check = check_file(path)
    if check.complete:
        summary = read_summary(path)
        return [] if summary is None else summary_topics(summary)
    if not allow_truncated:
        raise BagError(f'{path}: {check.problem}; run "hop-ros bag recover {bag_dir}" '
                       '(or pass --allow-truncated to use the readable part)')
    scan = FileScan(path)
    per: dict[int, int] = {}
    for _, channel, _ in scan.records():
        per[channel.id] = per.get(channel.id, 0) + 1
    return [(scan.schemas.get(c.schema_id), c, per.get(c.id, 0)) for c in scan.channels.values()]


def bag_topics(path: str | os.PathLike, *, allow_truncated: bool = False,
               warn: Warn | None = None) -> list[TopicSpec]:
    """Topics of a bag, typed by the schemas in its files; QoS as recorded in metadata.yaml
    (else in the files' channels). Disagreements go to ``warn``, one line each."""
    layout = bag_files(path)
    warn = warn or (lambda _text: None)
    for text in layout.warnings:
        warn(text)
    specs: dict[str, TopicSpec] = {}
    for f in layout.files:
        for schema, channel, count in file_topics(f, allow_truncated, layout.dir):
            spec = specs.get(channel.topic)
            if spec is None:
                spec = specs[channel.topic] = TopicSpec(
                    channel.topic, schema.name if schema else '',
                    md.parse_qos_yaml(channel.metadata.get('offered_qos_profiles', '')), 0)
            spec.message_count += count
    if layout.meta is not None:
        for text in type_mismatches(layout, {s.name: s.type_name for s in specs.values()}):
            warn(text)
        for t in layout.meta.topics:
            spec = specs.get(t.name)
            if spec is not None and t.offered_qos_profiles:
                spec.offered_qos_profiles = list(t.offered_qos_profiles)
    return list(specs.values())


def type_mismatches(layout: BagLayout, file_types: dict[str, str]) -> list[str]:
    """One line per topic whose metadata.yaml type is not the schema in its files."""
    out = []
    for t in layout.meta.topics if layout.meta else []:
        actual = file_types.get(t.name)
        if actual and t.type != actual:
            out.append(f'topic {t.name}: {layout.dir / md.METADATA_FILE} says {t.type}, its '
                       f'messages were recorded as {actual}; using {actual}')
    return out
