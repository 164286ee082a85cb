"""Message definitions and type hashes, read from the installed interface packages.

rosbag2 stores, per topic, the ``.msg`` text of the type followed by every type it depends on
(each after a line of 80 ``=`` and ``MSG: pkg/Type``), and the RIHS01 type hash that rosidl wrote
into ``share/<pkg>/msg/<Type>.json``. Both are taken from the files the ROS wheels install, so
the bag describes exactly the types the publishers used.
"""

from __future__ import annotations

import json
import os
import re
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

from hop_ros.bag.errors import BagError

SEPARATOR = '=' * 80
PRIMITIVES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring',
})
_TYPE_NAME = re.compile(r'^([A-Za-z][\w]*)/(?:msg/)?([A-Za-z][\w]*)$')
# Field type at the start of a line: optional package, name, then array/bound suffixes.
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z][\w]*(?:/[A-Za-z][\w]*)?)')


@dataclass(frozen=True)
class MessageType:
    """What a bag needs to know about one message type."""

    name: str            # 'sensor_msgs/msg/JointState'
    definition: str      # rosbag2 ros2msg schema text (dependency-expanded)
    type_hash: str       # 'RIHS01_...' ('' when the .json is missing)
    has_header: bool     # first field is std_msgs/Header: its stamp is the publish time


def split_type_name(type_name: str) -> tuple[str, str]:
    """('sensor_msgs', 'JointState') from 'sensor_msgs/msg/JointState' or 'sensor_msgs/JointState'."""
    match = _TYPE_NAME.match(type_name.strip())
    if not match:
        raise BagError(f'message type {type_name!r}: expected "pkg/msg/Type"')
    return match.group(1), match.group(2)


def full_type_name(type_name: str) -> str:
    pkg, name = split_type_name(type_name)
    return f'{pkg}/msg/{name}'


def share_dirs() -> list[Path]:
    """Install prefixes' share/ directories: AMENT_PREFIX_PATH first, then this interpreter's."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / 'share'
        if share.is_dir() and share not in seen:
            seen.append(share)
    return seen


def _interface_file(pkg: str, name: str, suffix: str) -> Path | None:
    for share in share_dirs():
        path = share / pkg / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    return None


def _msg_text(pkg: str, name: str) -> str:
    path = _interface_file(pkg, name, '.msg')
    if path is None:
        raise BagError(f'message type {pkg}/msg/{name}: no {pkg}/msg/{name}.msg under '
                       f'{", ".join(str(s) for s in share_dirs()) or "any share/ directory"}')
    return path.read_text(encoding='utf-8')


def _dependencies(text: str, pkg: str) -> list[str]:
    """Non-primitive field types of a .msg text as 'pkg/Type', sorted like rosbag2 (a std::set)."""
    deps: set[str] = set()
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        match = _FIELD_TYPE.match(line)
        if not match:
            continue
        base = match.group(1)  # 'string<=5', 'float64[3]' and constants reduce to a primitive
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            deps.add('std_msgs/Header')  # ROS 1 shorthand still accepted by rosidl
        elif '/' in base:
            deps.add(base)
        else:
            deps.add(f'{pkg}/{base}')
    return sorted(deps)


def message_definition(type_name: str) -> str:
    """The dependency-expanded ros2msg text rosbag2 writes as the schema of ``type_name``."""
    pkg, name = split_type_name(type_name)
    seen: set[str] = set()

    def expand(dep_pkg: str, dep_name: str) -> str:
        text = _msg_text(dep_pkg, dep_name)
        out = text
        for dep in _dependencies(text, dep_pkg):
            if dep in seen:
                continue
            seen.add(dep)
            sub_pkg, sub_name = dep.split('/')
            out += f'\n{SEPARATOR}\nMSG: {dep}\n' + expand(sub_pkg, sub_name)
        return out

    return expand(pkg, name)


def type_hash(type_name: str) -> str:
    """RIHS01 hash of ``type_name`` from its .json type description ('' if not installed)."""
    pkg, name = split_type_name(type_name)
    path = _interface_file(pkg, name, '.json')
    if path is None:
        return ''
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError) as exc:
        raise BagError(f'{path}: unreadable type description ({exc})') from None
    wanted = f'{pkg}/msg/{name}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''


def first_field_is_header(definition: str) -> bool:
    for raw in definition.splitlines():
        line = raw.split('#', 1)[0].strip()
        if line:
            return line.split()[0] in ('std_msgs/Header', 'std_msgs/msg/Header', 'Header')
    return False


def lookup(type_name: str) -> MessageType:
    """Everything a bag records about ``type_name`` (raises BagError if it is not installed)."""
    full = full_type_name(type_name)
    definition = message_definition(full)
    return MessageType(full, definition, type_hash(full), first_field_is_header(definition))


def header_stamp_ns(data: bytes) -> int | None:
    """The header stamp of a CDR message whose first field is std_msgs/Header, in ns.

    Reading 8 bytes at a fixed offset instead of deserializing keeps the recorder at full speed:
    the stamp (int32 sec, uint32 nanosec) is the first thing after the 4-byte encapsulation
    header, whose second byte says the byte order (0 big, 1 little endian).
    """
    if len(data) < 12:
        return None
    fmt = '<iI' if data[1] & 1 else '>iI'
    sec, nanosec = struct.unpack_from(fmt, data, 4)
    return sec * 1_000_000_000 + nanosec


def import_message_type(type_name: str):
    """The installed Python class of ``type_name`` ('pkg/msg/Type'); BagError if there is none.

    Importing the generated module needs no rclpy context, so the recorder, the player and the
    tests share this one lookup.
    """
    pkg, name = split_type_name(type_name)
    try:
        module = __import__(f'{pkg}.msg', fromlist=[name])
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(f'message type {pkg}/msg/{name}: not installed (no Python module '
                       f'{pkg}.msg with {name})') from None
