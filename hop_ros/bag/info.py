"""``bag info``: what a bag holds, in the layout of ``ros2 bag info``.

Types, counts and times come from the MCAP files themselves (their summary, or the readable
part of a truncated file when allowed), and every chunk is read and its CRC checked, so a
damaged chunk is named. ``metadata.yaml`` adds the distro; where it disagrees with the files
(counts, types) or cannot be read, that is a warning line.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from hop_ros.bag.errors import BagError
from hop_ros.bag.reader import bag_files, type_mismatches
from hop_ros.bag.scan import FileScan, check_file, read_summary, summary_topics, verify_chunks


@dataclass
class TopicCount:
    name: str
    type: str
    count: int = 0


@dataclass
class BagInfo:
    bag_dir: Path
    files: list[Path]
    size: int
    start_ns: int
    end_ns: int
    topics: list[TopicCount]
    distro: str = ''
    warnings: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)


def _file_counts(path: Path, bag_dir: Path, allow_truncated: bool, warnings: list[str]):
    """(start, end, {topic: [type, count]}) of one file; its chunks are verified."""
    recover = f'run "hop-ros bag recover {bag_dir}"'
    check = check_file(path)
    per: dict[str, list] = {}
    if check.complete:
        try:
            summary = read_summary(path)
        except BagError as exc:
            raise BagError(f'{exc}; {recover}') from None
        if summary is None or summary.statistics is None:
            raise BagError(f'{path}: no summary statistics (not written by a rosbag2 writer?)')
        for schema, channel, count in summary_topics(summary):
            entry = per.setdefault(channel.topic, [schema.name if schema else '', 0])
            entry[1] += count
        for damaged in verify_chunks(path, summary):
            warnings.append(f'{damaged.describe(path)}: its messages cannot be read; {recover} '
                            'to keep every intact chunk')
        stats = summary.statistics
        if stats.message_count == 0:
            return None, None, per
        return stats.message_start_time, stats.message_end_time, per
    if not allow_truncated:
        raise BagError(f'{path}: {check.problem}; {recover} '
                       '(or pass --allow-truncated to inspect the readable part)')
    scan = FileScan(path)
    start = end = None
    for schema, channel, message in scan.records():
        entry = per.setdefault(channel.topic, [schema.name, 0])
        entry[1] += 1
        start = message.log_time if start is None else min(start, message.log_time)
        end = message.log_time if end is None else max(end, message.log_time)
    warnings.append(f'{path.name}: {check.problem}; showing its readable prefix '
                    f'({scan.message_count} messages, {scan.good_bytes} bytes)')
    if scan.summary_line():
        warnings.append(f'{path.name}: {scan.summary_line()}')
    return start, end, per


def bag_info(path: str | os.PathLike, *, allow_truncated: bool = False) -> BagInfo:
    """What a bag holds, from its files; metadata.yaml's disagreements become warnings."""
    layout = bag_files(path)
    warnings: list[str] = list(layout.warnings)
    topics: dict[str, TopicCount] = {}
    if layout.meta is not None:  # metadata.yaml's order, which is the recording order
        for t in layout.meta.topics:
            topics[t.name] = TopicCount(t.name, '')
    starts, ends = [], []
    for f in layout.files:
        start, end, per = _file_counts(f, layout.dir, allow_truncated, warnings)
        if start is not None:
            starts.append(start)
            ends.append(end)
        for name, (type_name, count) in per.items():
            entry = topics.setdefault(name, TopicCount(name, type_name))
            entry.type = entry.type or type_name
            entry.count += count
    if layout.meta is not None:
        warnings += type_mismatches(layout, {t.name: t.type for t in topics.values()})
        for t in layout.meta.topics:
            entry = topics[t.name]
            entry.type = entry.type or t.type  # a topic without messages has no schema
            if entry.count != t.message_count:
                warnings.append(f'topic {t.name}: metadata.yaml says {t.message_count} '
                                f'messages, the files hold {entry.count}')
    return BagInfo(layout.dir, layout.files, sum(f.stat().st_size for f in layout.files),
                   min(starts) if starts else 0, max(ends) if ends else 0,
                   list(topics.values()), layout.distro, warnings)


def _size(n: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{n} B'
        n /= 1024
    return f'{n} B'


def _stamp(ns: int) -> str:
    sec, rest = divmod(ns, 1_000_000_000)
    return (time.strftime('%b %d %Y %H:%M:%S', time.localtime(sec)) + f'.{rest // 1_000_000:03d}'
            + f' ({sec}.{rest:09d})')


def format_info(info: BagInfo) -> str:
    pad = 19
    lines = ['', 'Files:'.ljust(pad) + ('\n' + ' ' * pad).join(f.name for f in info.files),
             'Bag size:'.ljust(pad) + _size(info.size),
             'Storage id:'.ljust(pad) + 'mcap',
             'ROS Distro:'.ljust(pad) + (info.distro or 'unknown'),
             'Duration:'.ljust(pad) + f'{(info.end_ns - info.start_ns) / 1e9:.9f}s',
             'Start:'.ljust(pad) + _stamp(info.start_ns),
             'End:'.ljust(pad) + _stamp(info.end_ns),
             'Messages:'.ljust(pad) + str(info.message_count)]
    topic_lines = [f'Topic: {t.name} | Type: {t.type} | Count: {t.count} | '
                   'Serialization Format: cdr' for t in info.topics]
    lines.append('Topic information: ' + ('\n' + ' ' * pad).join(topic_lines))
    lines += ['Service:'.ljust(pad) + '0', 'Service information: ']
    lines += [f'warning: {w}' for w in info.warnings]
    return '\n'.join(lines)
