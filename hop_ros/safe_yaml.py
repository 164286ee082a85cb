"""The one way hop_ros reads a YAML file a user can hand it (patterns, parameter files, metadata).

``yaml.safe_load`` alone builds only plain data, but it still accepts an alias bomb: a few
hundred bytes of nested ``*aliases`` that any later walk (a repr in an error message, a copy)
expands into gigabytes. So here a file is size-capped before it is read, what the aliases expand
to is counted (PyYAML's own dumper writes an alias for every object it meets twice, so benign
ones are accepted), recursive aliases and deep nesting are refused, and every problem is a
:class:`YamlFileError` with a short one-line message naming the file. A leaf module: it imports
only PyYAML, so hop_ros.model can use it.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml

MAX_BYTES = 64 * 1024   # a pattern of the most genes allowed is ~15 KB, a parameter file ~1 KB
MAX_DEPTH = 32          # nested collections; our files use 3
# Nodes a document may have with its aliases expanded: a 64 KiB file holds at most ~33,000
# ("[1,1,...]"), the largest pattern ~2,000; the 344-byte "billion laughs" 5 million. A file
# allowed more bytes is allowed as many nodes as it could hold without aliases.
MAX_NODES = 100_000
_SHORT = 120            # characters of a quoted snippet or path in a message



class _Loader(getattr(yaml, 'CSafeLoader', yaml.SafeLoader)):
    """The safe loader (libyaml's when the wheel has it: parsing costs ~1/3 of pure Python),
    reading ``1e-3`` and ``2.5e3`` as numbers, as YAML 1.2 and ROS parameter files do (PyYAML's
    YAML 1.1 rules make them strings, so ``grid_step: 1e-3`` would be refused as text)."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$'),
    list('-+.0123456789'))
_LOADER = _Loader


class YamlFileError(ValueError):
    """A YAML input that cannot be read or is refused; the message is one short line,
    ``source: reason`` (``reason`` alone for callers that phrase their own)."""

    def __init__(self, source: Any, reason: str) -> None:
        self.source, self.reason = _clip(source), reason
        super().__init__(f'{self.source}: {reason}')


def load_file(path: str | Path, what: str = 'YAML file', max_bytes: int = MAX_BYTES) -> Any:
    """The document in ``path``: read at most ``max_bytes``, refused if bigger, not UTF-8,
    not a regular file, invalid YAML, expanding to more than MAX_NODES nodes, with a recursive
    alias, or nested deeper than MAX_DEPTH."""
    path = Path(path)
    try:
        info = os.stat(path)
        # A FIFO or a device would block or never end: only plain files are opened.
        regular = stat.S_ISREG(info.st_mode)
        if regular and info.st_size <= max_bytes:
            with open(path, 'rb') as fh:
                data = fh.read(max_bytes + 1)   # the file may have grown since the stat
    except OSError as exc:
        raise YamlFileError(path, f'cannot read {what} ({exc.strerror or exc})') from None
    except ValueError:   # a NUL in the path
        raise YamlFileError(repr(str(path)), f'not a valid path (expected a {what})') from None
    if not regular:
        raise YamlFileError(path, f'not a regular file (expected a {what})')
    size = info.st_size if info.st_size > max_bytes else len(data)
    if size > max_bytes:
        raise YamlFileError(path, f'{_size(size)}: expected a {what} of at most '
                                  f'{_size(max_bytes)}')
    return loads(data, source=str(path), what=what, max_nodes=max(MAX_NODES, max_bytes // 2))


def loads(data: str | bytes, source: str = '<string>', what: str = 'YAML document',
          max_nodes: int = MAX_NODES) -> Any:
    """The document in ``data`` (checked as :func:`load_file` does, without the size cap)."""
    if isinstance(data, bytes):
        try:
            data = data.decode('utf-8')
        except UnicodeDecodeError as exc:
            raise YamlFileError(source, f'not a text file (byte {exc.start} is not UTF-8; '
                                        f'expected a {what})') from None
    try:
        _check_events(data, source, max_nodes)
        return yaml.load(data, Loader=_LOADER)  # noqa: S506 - a safe loader
    except YamlFileError:
        raise
    except yaml.MarkedYAMLError as exc:
        where = f'line {exc.problem_mark.line + 1}: ' if exc.problem_mark else ''
        raise YamlFileError(source, f'not valid YAML ({where}'
                                    f'{_clip(exc.problem or exc.context or "syntax error")})'
                            ) from None
    except yaml.YAMLError as exc:
        raise YamlFileError(source, f'not valid YAML ({_clip(exc)})') from None
    except (ValueError, OverflowError, TypeError, AttributeError, KeyError, IndexError) as exc:
        # A scalar PyYAML's constructor cannot build, reported as whatever it raises: an int
        # of more digits than Python converts (ValueError), 2024-02-30 (ValueError),
        # '!!timestamp nope' (AttributeError), '!!bool maybe' (KeyError).
        raise YamlFileError(source, f'not valid YAML (a value it cannot build: '
                                    f'{_clip(exc, 60)})') from None


def _check_events(text: str, source: str, max_nodes: int) -> None:
    """Bound what the document expands to, from the event stream, before anything is built."""
    depth = 0
    total = 0                            # nodes so far, aliases counted expanded
    starts: list[tuple[int, str | None]] = []   # (total, anchor) of each open collection
    sizes: dict[str, int | None] = {}    # anchor -> nodes of its value (None: still open)
    for event in yaml.parse(text, Loader=_LOADER):
        line = event.start_mark.line + 1
        if isinstance(event, yaml.AliasEvent):
            if event.anchor in sizes and sizes[event.anchor] is None:
                raise YamlFileError(source, f'line {line}: YAML alias *{_clip(event.anchor, 20)} '
                                            f'refers to a collection that contains it')
            total += sizes.get(event.anchor) or 1   # an unknown anchor: the composer says so
        elif isinstance(event, yaml.ScalarEvent):
            total += 1
            if event.anchor is not None:
                sizes[event.anchor] = 1
        elif isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise YamlFileError(source, f'line {line}: nested deeper than {MAX_DEPTH} '
                                            f'levels')
            total += 1
            starts.append((total, event.anchor))
            if event.anchor is not None:
                sizes[event.anchor] = None
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1
            start, anchor = starts.pop()
            if anchor is not None:
                sizes[anchor] = total - start + 1
        if total > max_nodes:
            raise YamlFileError(source, f'line {line}: more than {max_nodes} values with its '
                                        f'YAML aliases expanded (an alias bomb?)')


def _clip(text: Any, limit: int = _SHORT) -> str:
    text = ' '.join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def _size(n: int) -> str:
    return f'{n} bytes' if n < 1024 else (f'{n / 1024:.0f} KiB' if n < 1024 ** 2
                                          else f'{n / 1024 ** 2:.1f} MiB')
