"""rosbag2's bag metadata (version 9): ``metadata.yaml``, the ``rosbag2`` MCAP record, QoS.

``metadata.yaml`` is the bag's table of contents, written atomically (temp file + rename) so a
crash while writing it never leaves half a file, and without YAML anchors (rosbag2's C++ reader
and other tools read it as plain YAML). Each MCAP file also carries the same metadata in a
Metadata record named ``rosbag2`` (key ``serialized_metadata``), as rosbag2_storage_mcap writes
it, so a lone ``.mcap`` still says which distro wrote it and how its topics were offered.

QoS profiles use the version-9 form: a list of dicts with policy names as strings. This module
is the one place that converts QoS: :func:`qos_dict` from hop_ros's plain :class:`Qos`,
:func:`offered_qos_dict` from a profile the graph reports, :func:`replay_qos` back to a ``Qos``.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from hop_ros import safe_yaml
from hop_ros.bag.errors import BagError
from hop_ros.files import atomic_write_text
from hop_ros.interfaces import Qos

METADATA_FILE = 'metadata.yaml'
VERSION = 9
# The MCAP Metadata record rosbag2_storage_mcap writes and reads (name, key).
ROSBAG2_RECORD = 'rosbag2'
SERIALIZED_METADATA = 'serialized_metadata'
# rmw's "infinite" duration as rosbag2 writes it.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}
_INFINITE_NS = INFINITE['sec'] * 1_000_000_000 + INFINITE['nsec']
# Far above any real metadata (a topic costs ~1 KB), far below what would hurt to parse.
MAX_METADATA_BYTES = 16 * 1024 * 1024
# rclpy's major version -> the distro whose wheels carry it (ros-rclpy has no distro in its name).
RCLPY_DISTROS = {7: 'jazzy', 9: 'kilted'}
KNOWN_DISTROS = ('humble', 'iron', 'jazzy', 'kilted', 'lyrical', 'rolling')


# --- which distro writes ----------------------------------------------------------------------

def detect_ros_distro(env: Mapping[str, str],
                      version_of: Callable[[str], str | None]) -> str:
    """The ROS 2 distro of this installation ('' if unknown), from what is at hand.

    ``ROS_DISTRO`` first (a sourced ROS install sets it, as rosbag2 reads it); else the wheels:
    a ``ros-<distro>-rclpy`` meta-package if installed, else the major version of ``ros-rclpy``
    (Jazzy ships 7.x, Kilted 9.x). ``version_of(dist)`` returns an installed version or None.
    """
    distro = env.get('ROS_DISTRO', '').strip().lower()
    if distro:
        return distro
    for name in KNOWN_DISTROS:
        if version_of(f'ros-{name}-rclpy'):
            return name
    version = version_of('ros-rclpy')
    if version:
        try:
            return RCLPY_DISTROS.get(int(version.split('.')[0]), '')
        except ValueError:
            return ''
    return ''


@functools.lru_cache(maxsize=None)
def _installed_version(dist: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version(dist)
    except PackageNotFoundError:
        return None


def ros_distro() -> str:
    """The distro that writes bags from this process (see :func:`detect_ros_distro`)."""
    return detect_ros_distro(os.environ, _installed_version)


# --- QoS --------------------------------------------------------------------------------------

def _duration(ns: int | None) -> dict:
    if ns is None or ns <= 0 or ns >= _INFINITE_NS:
        return dict(INFINITE)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_dict(qos: Qos, *, keep_all: bool = False) -> dict:
    """One of hop_ros's QoS definitions (hop_ros.interfaces) in rosbag2's metadata form."""
    return {
        'history': 'keep_all' if keep_all else 'keep_last',
        'depth': int(qos.depth),
        'reliability': 'reliable' if qos.reliable else 'best_effort',
        'durability': 'transient_local' if qos.transient_local else 'volatile',
        'deadline': dict(INFINITE),
        'lifespan': dict(INFINITE),
        'liveliness': 'automatic',
        'liveliness_lease_duration': dict(INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


def offered_qos_dict(profile: Any) -> dict:
    """An rclpy QoSProfile (as the graph reports a writer's offer) in rosbag2's form.

    Read by attribute, so this module needs no rclpy: policies are enums whose names are
    rosbag2's words, durations have ``nanoseconds``.
    """
    def word(policy) -> str:
        return policy.name.lower()

    return {
        'history': word(profile.history),
        'depth': int(profile.depth),
        'reliability': word(profile.reliability),
        'durability': word(profile.durability),
        'deadline': _duration(int(profile.deadline.nanoseconds)),
        'lifespan': _duration(int(profile.lifespan.nanoseconds)),
        'liveliness': word(profile.liveliness),
        'liveliness_lease_duration': _duration(int(profile.liveliness_lease_duration.nanoseconds)),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


# DDS discovery does not carry a writer's history depth (recorded offers say depth 0): a replay
# then gets a deep history, so playing faster than live does not overrun a slow subscriber.
UNKNOWN_DEPTH = 1000
_COMPAT_KEYS = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')


def replay_qos(offers: list[dict], depth: int = 0) -> Qos:
    """The QoS to offer a topic with on replay: rosbag2's choice.

    The recorded profile if all recorded offers agree on the policies that decide matching,
    else the ROS default (reliable, volatile, depth 10). ``depth`` > 0 overrides the depth.
    """
    qos = Qos(depth=10)
    if offers and all(all(o.get(k) == offers[0].get(k) for k in _COMPAT_KEYS) for o in offers):
        first = offers[0]
        qos = Qos(depth=int(first.get('depth') or 0) or UNKNOWN_DEPTH,
                  reliable=first.get('reliability') != 'best_effort',
                  transient_local=first.get('durability') == 'transient_local')
    if depth:
        qos = Qos(depth=depth, reliable=qos.reliable, transient_local=qos.transient_local)
    return qos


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
    ros_distro: str = field(default_factory=ros_distro)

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


def qos_yaml(profiles: list[dict]) -> str:
    """The string rosbag2's MCAP plugin stores in a channel's ``offered_qos_profiles``."""
    if not profiles:
        return ''
    return dump_yaml(list(profiles))


def parse_qos_yaml(text: str) -> list[dict]:
    """A channel's ``offered_qos_profiles`` string back to dicts ([] if unreadable)."""
    if not text or not text.strip():
        return []
    try:
        data = safe_yaml.loads(text, source='offered_qos_profiles')
    except safe_yaml.YamlFileError:
        return []
    return [d for d in data if isinstance(d, dict)] if isinstance(data, list) else []


def _info_dict(meta: BagMetadata) -> dict[str, Any]:
    """The BagMetadata node itself (what rosbag2's YAML encoder writes for a BagMetadata)."""
    return {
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
    }


def to_dict(meta: BagMetadata) -> dict[str, Any]:
    """What ``metadata.yaml`` holds."""
    return {'rosbag2_bagfile_information': _info_dict(meta)}


class _PlainDumper(yaml.SafeDumper):
    """Never writes anchors/aliases: one offer list shared by two topics is written twice."""

    def ignore_aliases(self, data) -> bool:
        return True


def dump_yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_PlainDumper, sort_keys=False, default_flow_style=False)


def write_metadata(bag_dir: str | os.PathLike, meta: BagMetadata) -> Path:
    return atomic_write_text(Path(bag_dir) / METADATA_FILE, dump_yaml(to_dict(meta)))


def rosbag2_record(meta: BagMetadata) -> dict[str, str]:
    """The data of the ``rosbag2`` MCAP Metadata record (rosbag2_storage_mcap's layout)."""
    return {SERIALIZED_METADATA: dump_yaml(_info_dict(meta))}


def _parse_yaml(data: bytes, source: str) -> Any:
    """A YAML document a user may hand us, through the one safe loader (aliases bounded, UTF-8,
    nesting limited), at most MAX_METADATA_BYTES; a BagError with one short line otherwise."""
    if len(data) > MAX_METADATA_BYTES:
        raise BagError(f'{source}: {len(data)} bytes, more than the {MAX_METADATA_BYTES} a '
                       'metadata file may have')
    try:
        return safe_yaml.loads(data, source=source, what='bag metadata file')
    except safe_yaml.YamlFileError as exc:
        raise BagError(f'{source}: not readable YAML ({exc.reason})') from None


def read_metadata(bag_dir: str | os.PathLike) -> BagMetadata:
    """Parse ``bag_dir/metadata.yaml``; BagError naming the file if it is missing or malformed."""
    path = Path(bag_dir) / METADATA_FILE
    if not path.exists():
        raise BagError(f'{path}: no such file')
    try:
        with open(path, 'rb') as fh:
            data = fh.read(MAX_METADATA_BYTES + 1)
    except FileNotFoundError:
        raise BagError(f'{path}: no such file') from None
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    doc = _parse_yaml(data, str(path))
    if not isinstance(doc, dict) or not isinstance(doc.get('rosbag2_bagfile_information'), dict):
        raise BagError(f'{path}: not a rosbag2 metadata file (no rosbag2_bagfile_information)')
    return from_dict(doc['rosbag2_bagfile_information'], str(path))


def read_rosbag2_record(data: Mapping[str, str], source: str) -> BagMetadata:
    """The BagMetadata in a ``rosbag2`` MCAP record (BagError if it is unreadable)."""
    text = data.get(SERIALIZED_METADATA, '')
    doc = _parse_yaml(text.encode('utf-8'), f'{source} (rosbag2 record)')
    if not isinstance(doc, dict):
        raise BagError(f'{source}: rosbag2 record holds no metadata')
    meta = from_dict(doc, f'{source} (rosbag2 record)')
    if not meta.ros_distro and data.get('ROS_DISTRO'):  # rosbag2 before metadata version 8
        meta.ros_distro = str(data['ROS_DISTRO'])
    return meta


def from_dict(info: dict, source: str) -> BagMetadata:
    """A BagMetadata from rosbag2's BagMetadata node; BagError naming ``source`` if malformed."""
    try:
        topics = []
        for entry in info.get('topics_with_message_count') or []:
            tm = entry['topic_metadata']
            qos = tm.get('offered_qos_profiles') or []
            if isinstance(qos, str):  # metadata version <= 8 stores it as a YAML string
                qos = parse_qos_yaml(qos)
            topics.append(TopicInfo(
                name=str(tm['name']), type=str(tm['type']),
                serialization_format=str(tm.get('serialization_format', 'cdr')),
                offered_qos_profiles=[dict(q) for q in qos if isinstance(q, dict)],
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
            custom_data={str(k): str(v) for k, v in (info.get('custom_data') or {}).items()},
            storage_identifier=str(info.get('storage_identifier', 'mcap')),
            version=int(info.get('version', VERSION)),
            ros_distro=str(info.get('ros_distro', '') or ''))
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        what = str(exc)[:80]
        raise BagError(f'{source}: not a rosbag2 metadata file (bad or missing field '
                       f'{what})') from None
