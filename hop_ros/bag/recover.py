"""``bag recover``: make a valid bag out of what a killed recorder left behind.

Originals are never modified: a file without its footer, or with a damaged chunk or summary,
has every intact chunk copied into ``<name>.recovered.mcap`` beside it (written by the same
writer as every bag; a damaged chunk is skipped and reading goes on at the next intact one),
and ``metadata.yaml`` is rebuilt to list the complete files (the previous one is kept as
``metadata.yaml.bak``, numbered if that exists).
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from hop_ros.bag import metadata as md
from hop_ros.bag.errors import BagError
from hop_ros.bag.reader import file_metadata, natural_key
from hop_ros.bag.scan import FileScan, check_file, read_summary, summary_topics, verify_chunks
from hop_ros.bag.typesupport import MessageType, first_field_is_header
from hop_ros.bag.writer import McapFileWriter

RECOVERED_SUFFIX = '.recovered.mcap'
# What recover writes: <name>.recovered.mcap, or <name>.recoveredN.mcap when that exists.
_RECOVERED = re.compile(r'\.recovered\d*\.mcap$')


@dataclass
class FileOutcome:
    source: str
    used: str                # file now listed in metadata.yaml ('' if nothing was readable)
    messages: int
    problem: str = ''        # what was wrong with the source ('' if it was complete)


@dataclass
class RecoverReport:
    bag_dir: Path
    files: list[FileOutcome] = field(default_factory=list)
    metadata_backup: str = ''

    @property
    def message_count(self) -> int:
        return sum(f.messages for f in self.files)

    def lines(self) -> list[str]:
        out = []
        for f in self.files:
            if not f.problem:
                out.append(f'{f.source}: complete, {f.messages} messages, kept')
            elif f.used:
                out.append(f'{f.source}: {f.problem}; {f.messages} messages recovered into '
                           f'{f.used}')
            else:
                out.append(f'{f.source}: {f.problem}; nothing readable, left out')
        out.append(f'{self.bag_dir / md.METADATA_FILE}: rewritten, {self.message_count} '
                   f'messages in {sum(1 for f in self.files if f.used)} file(s)'
                   + (f' (previous kept as {self.metadata_backup})' if self.metadata_backup
                      else ''))
        return out


def _source_files(bag_dir: Path) -> list[Path]:
    # Earlier recover outputs are never sources: their originals are copied again instead, so
    # listing them as well would count every recovered message twice.
    names = {p.name for p in bag_dir.glob('*.mcap') if not _RECOVERED.search(p.name)}
    try:
        meta = md.read_metadata(bag_dir)
        names.update(f.path for f in meta.files
                     if not _RECOVERED.search(f.path) and (bag_dir / f.path).is_file())
    except BagError:
        pass  # a missing or damaged metadata.yaml is what we are here to rebuild
    return sorted((bag_dir / n for n in names), key=natural_key)


class _Topics:
    """Topic metadata gathered from the files' channel and schema records."""

    def __init__(self) -> None:
        self.by_name: dict[str, md.TopicInfo] = {}

    def add(self, channel, schema, count: int) -> None:
        info = self.by_name.get(channel.topic)
        if info is None:
            info = self.by_name[channel.topic] = md.TopicInfo(
                name=channel.topic, type=schema.name if schema else '',
                offered_qos_profiles=md.parse_qos_yaml(
                    channel.metadata.get('offered_qos_profiles', '')),
                type_description_hash=channel.metadata.get('topic_type_hash', ''))
        info.message_count += count


def _complete_file(path: Path, topics: _Topics) -> tuple[md.FileInfo | None, str]:
    """A complete file's FileInfo if its summary and every chunk check out, else (None, why).

    A file with a footer can still have a damaged chunk or summary; keeping it would leave a bag
    the strict reader refuses (with the advice to run recover), so such a file is copied too.
    """
    try:
        summary = read_summary(path)
    except BagError as exc:  # a damaged summary: copy the data section instead
        return None, str(exc).split(': ', 1)[-1]
    if summary is None or summary.statistics is None:
        return None, 'no summary statistics'
    damaged = verify_chunks(path, summary)
    if damaged:
        return None, '; '.join(d.text() for d in damaged)
    stats = summary.statistics
    for schema, channel, count in summary_topics(summary):
        topics.add(channel, schema, count)
    return md.FileInfo(path.name, stats.message_start_time,
                       stats.message_end_time - stats.message_start_time,
                       stats.message_count), ''


def _recovered_name(source: Path) -> Path:
    base = source.name.removesuffix('.mcap')
    candidate = source.with_name(base + RECOVERED_SUFFIX)
    n = 1
    while candidate.exists():
        candidate = source.with_name(f'{base}.recovered{n}.mcap')
        n += 1
    return candidate


def _copy_readable(source: Path, topics: _Topics) -> tuple[md.FileInfo | None, FileScan]:
    scan = FileScan(source)
    target = _recovered_name(source)
    writer: McapFileWriter | None = None
    counts: dict[int, int] = {}
    try:
        for schema, channel, message in scan.records():
            if writer is None:
                writer = McapFileWriter(target, max_chunk_interval=None)
            if channel.topic not in writer.channels:
                mtype = MessageType(schema.name, schema.data.decode(),
                                    channel.metadata.get('topic_type_hash', ''),
                                    first_field_is_header(schema.data.decode()))
                writer.add_channel(channel.topic, mtype, md.parse_qos_yaml(
                    channel.metadata.get('offered_qos_profiles', '')))
            writer.write(channel.topic, message.data, message.log_time, message.publish_time)
            counts[channel.id] = counts.get(channel.id, 0) + 1
    finally:
        if writer is not None:
            writer.close()
    for channel in scan.channels.values():
        topics.add(channel, scan.schemas.get(channel.schema_id), counts.get(channel.id, 0))
    return (writer.file_info if writer is not None else None), scan


def recover_bag(bag_dir: str | os.PathLike) -> RecoverReport:
    bag_dir = Path(bag_dir)
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir}: no such bag directory')
    sources = _source_files(bag_dir)
    if not sources:
        raise BagError(f'{bag_dir}: no .mcap files to recover')
    report = RecoverReport(bag_dir)
    topics = _Topics()
    files: list[md.FileInfo] = []
    for source in sources:
        try:
            check = check_file(source)
        except BagError as exc:
            report.files.append(FileOutcome(source.name, '', 0,
                                            str(exc).split(': ', 1)[-1]))
            continue
        problem = check.problem
        if check.complete:
            info, problem = _complete_file(source, topics)
            if info is not None:
                files.append(info)
                report.files.append(FileOutcome(source.name, source.name, info.message_count))
                continue
        info, scan = _copy_readable(source, topics)
        if scan.problem and scan.problem not in problem:
            problem += f'; {scan.problem}'
        lost = scan.summary_line()
        if lost and lost not in problem:
            problem += f'; {lost}'
        if info is not None:
            files.append(info)
        report.files.append(FileOutcome(source.name, info.path if info else '',
                                        scan.message_count, problem))
    if not files:
        raise BagError(f'{bag_dir}: no readable messages in {", ".join(s.name for s in sources)}')
    old = bag_dir / md.METADATA_FILE
    if old.exists():
        backup = bag_dir / (md.METADATA_FILE + '.bak')
        n = 1
        while backup.exists():
            backup = bag_dir / f'{md.METADATA_FILE}.bak{n}'
            n += 1
        shutil.copy2(old, backup)
        report.metadata_backup = backup.name
    md.write_metadata(bag_dir, md.BagMetadata(topics=list(topics.by_name.values()), files=files,
                                              ros_distro=_original_distro(bag_dir, sources)))
    return report


def _original_distro(bag_dir: Path, sources: list[Path]) -> str:
    """The distro that recorded the bag: its metadata.yaml's, else a file's rosbag2 record."""
    try:
        return md.read_metadata(bag_dir).ros_distro
    except BagError:
        pass
    for source in sources:
        if check_file(source).complete:
            meta = file_metadata(source)
            if meta is not None and meta.ros_distro:
                return meta.ros_distro
    return md.ros_distro()
