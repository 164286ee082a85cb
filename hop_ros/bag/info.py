"""``bag info``: what a bag holds, in the layout of ``ros2 bag info``.

Counts and times come from the MCAP files themselves (their summary, or the readable prefix of
a truncated file when allowed), types and QoS from ``metadata.yaml``; a disagreement between the
two is reported, since it means the bag was not closed cleanly.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import SeekingReader

from hop_ros.bag.errors import BagError
from hop_ros.bag.reader import PrefixScan, _describe, bag_files, check_file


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
    """(start, end, {topic: (type, count)}) of one file."""
    check = check_file(path)
    per: dict[str, list] = {}
    if check.complete:
        with open(path, 'rb') as fh:
            try:
                summary = SeekingReader(fh).get_summary()
            except Exception as exc:  # noqa: BLE001 - damaged summary is a user-facing error
                raise BagError(f'{path}: damaged summary ({_describe(exc)}); '
                               f'run "hop-ros bag recover {bag_dir}"') from None
        if summary is None or summary.statistics is None:
            raise BagError(f'{path}: no summary statistics (not written by a rosbag2 writer?)')
        stats = summary.statistics
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            per[channel.topic] = [schema.name if schema else '',
                                  stats.channel_message_counts.get(channel.id, 0)]
        if stats.message_count == 0:
            return None, None, per
        return stats.message_start_time, stats.message_end_time, per
    if not allow_truncated:
        raise BagError(f'{path}: {check.problem}; run "hop-ros bag recover {bag_dir}" '
                       '(or pass --allow-truncated to inspect the readable prefix)')
    scan = PrefixScan(path)
    start = end = None
    for schema, channel, message in scan.records():
        entry = per.setdefault(channel.topic, [schema.name, 0])
        entry[1] += 1
        start = message.log_time if start is None else min(start, message.log_time)
        end = message.log_time if end is None else max(end, message.log_time)
    warnings.append(f'{path.name}: {check.problem}; showing its readable prefix '
                    f'({scan.message_count} messages, {scan.good_bytes} bytes)')
    return start, end, per


def bag_info(path: str | os.PathLike, *, allow_truncated: bool = False) -> BagInfo:
    bag_dir, files, meta = bag_files(path)
    warnings: list[str] = []
    topics: dict[str, TopicCount] = {}
    if meta is not None:
        for t in meta.topics:
            topics[t.name] = TopicCount(t.name, t.type)
    starts, ends = [], []
    for f in files:
        start, end, per = _file_counts(f, bag_dir, allow_truncated, warnings)
        if start is not None:
            starts.append(start)
            ends.append(end)
        for name, (type_name, count) in per.items():
            entry = topics.setdefault(name, TopicCount(name, type_name))
            entry.count += count
    if meta is not None:
        for t in meta.topics:
            actual = topics[t.name].count
            if actual != t.message_count:
                warnings.append(f'topic {t.name}: metadata.yaml says {t.message_count} messages, '
                                f'the files hold {actual}')
    return BagInfo(bag_dir, files, sum(f.stat().st_size for f in files),
                   min(starts) if starts else 0, max(ends) if ends else 0,
                   list(topics.values()), meta.ros_distro if meta else '', warnings)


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
