"""rosbag2's ``metadata.yaml`` (version 9): the bag's table of contents.

Written atomically (temp file + rename) so a crash while writing it never leaves half a file.
QoS profiles use the version-9 form: a YAML list of dicts with policy names as strings.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hop_ros import safe_yaml
from hop_ros.bag.errors import BagError
from hop_ros.files import atomic_write_text

METADATA_FILE = 'metadata.yaml'
VERSION = 9
ROS_DISTRO = 'kilted'
# rmw's "infinite" duration as rosbag2 writes it.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
# A table of contents is ~0.5 KB per topic and per split file: this is thousands of each.
METADATA_MAX_BYTES = 1024 * 1024


@dataclass
class TopicInfo:
    name: str
    type: str
    serialization_format: str = 'cdr'
    offered_qos_profiles: list[dict] = field(default_factory=list)
    type_description_hash: str = ''
    message_count: int = 0


@dataclass
class FileInfo:
    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    topics: list[TopicInfo] = field(default_factory=list)
    files: list[FileInfo] = field(default_factory=list)
    compression_format: str = ''
    compression_mode: str = ''
    custom_data: dict[str, str] = field(default_factory=dict)
    storage_identifier: str = 'mcap'
    version: int = VERSION
    ros_distro: str = ROS_DISTRO

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.files)

    @property
    def starting_time_ns(self) -> int:
        starts = [f.starting_time_ns for f in self.files if f.message_count]
        return min(starts) if starts else 0

    @property
    def duration_ns(self) -> int:
        ends = [f.starting_time_ns + f.duration_ns for f in self.files if f.message_count]
        return max(ends) - self.starting_time_ns if ends else 0

    def topic(self, name: str) -> TopicInfo | None:
        return next((t for t in self.topics if t.name == name), None)


def default_qos_dict(*, reliable: bool = True, transient_local: bool = False,
                     keep_all: bool = False, depth: int = 10) -> dict:
    """A QoS profile dict in rosbag2's version-9 form."""
    return {
        'history': 'keep_all' if keep_all else 'keep_last',
        'depth': int(depth),
        'reliability': 'reliable' if reliable else 'best_effort',
        'durability': 'transient_local' if transient_local else 'volatile',
        'deadline': dict(INFINITE),
        'lifespan': dict(INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


def qos_yaml(profiles: list[dict]) -> str:
    """The string rosbag2's MCAP plugin stores in a channel's ``offered_qos_profiles``."""
    if not profiles:
        return ''
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False)


def parse_qos_yaml(text: str) -> list[dict]:
    if not text or not text.strip():
        return []
    try:
        data = safe_yaml.loads(text, source='offered_qos_profiles')
    except safe_yaml.YamlFileError:
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []


def to_dict(meta: BagMetadata) -> dict[str, Any]:
    return {'rosbag2_bagfile_information': {
        'version': meta.version,
        'storage_identifier': meta.storage_identifier,
        'duration': {'nanoseconds': meta.duration_ns},
        'starting_time': {'nanoseconds_since_epoch': meta.starting_time_ns},
        'message_count': meta.message_count,
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': t.name,
                'type': t.type,
                'serialization_format': t.serialization_format,
                'offered_qos_profiles': list(t.offered_qos_profiles),
                'type_description_hash': t.type_description_hash,
            }, 'message_count': t.message_count}
            for t in meta.topics
        ],
        'compression_format': meta.compression_format,
        'compression_mode': meta.compression_mode,
        'relative_file_paths': [f.path for f in meta.files],
        'files': [
            {'path': f.path,
             'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
             'duration': {'nanoseconds': f.duration_ns},
             'message_count': f.message_count}
            for f in meta.files
        ],
        'custom_data': dict(meta.custom_data),
        'ros_distro': meta.ros_distro,
    }}


def write_metadata(bag_dir: str | os.PathLike, meta: BagMetadata) -> Path:
    return atomic_write_text(Path(bag_dir) / METADATA_FILE,
                             yaml.safe_dump(to_dict(meta), sort_keys=False,
                                            default_flow_style=False))


def read_metadata(bag_dir: str | os.PathLike) -> BagMetadata:
    """Parse ``bag_dir/metadata.yaml``; BagError naming the file if it is missing or malformed."""
    path = Path(bag_dir) / METADATA_FILE
    if not path.exists():
        raise BagError(f'{path}: no such file')
    try:
        data = safe_yaml.load_file(path, what='bag metadata file', max_bytes=METADATA_MAX_BYTES)
    except safe_yaml.YamlFileError as exc:
        raise BagError(f'{path}: not readable YAML ({exc.reason})') from None
    try:
        info = data['rosbag2_bagfile_information']
        topics = []
        for entry in info.get('topics_with_message_count') or []:
            tm = entry['topic_metadata']
            qos = tm.get('offered_qos_profiles') or []
            if isinstance(qos, str):  # metadata version <= 8 stores it as a YAML string
                qos = parse_qos_yaml(qos)
            topics.append(TopicInfo(
                name=str(tm['name']), type=str(tm['type']),
                serialization_format=str(tm.get('serialization_format', 'cdr')),
                offered_qos_profiles=list(qos),
                type_description_hash=str(tm.get('type_description_hash', '') or ''),
                message_count=int(entry.get('message_count', 0))))
        files = []
        for entry in info.get('files') or []:
            files.append(FileInfo(
                path=str(entry['path']),
                starting_time_ns=int(entry['starting_time']['nanoseconds_since_epoch']),
                duration_ns=int(entry['duration']['nanoseconds']),
                message_count=int(entry['message_count'])))
        if not files:
            files = [FileInfo(path=str(p)) for p in info.get('relative_file_paths') or []]
        return BagMetadata(
            topics=topics, files=files,
            compression_format=str(info.get('compression_format', '') or ''),
            compression_mode=str(info.get('compression_mode', '') or ''),
            custom_data=dict(info.get('custom_data') or {}),
            storage_identifier=str(info.get('storage_identifier', 'mcap')),
            version=int(info.get('version', VERSION)),
            ros_distro=str(info.get('ros_distro', '') or ''))
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagError(f'{path}: not a rosbag2 metadata file (bad or missing field {exc})') from None
