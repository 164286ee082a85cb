"""The one code path that writes bags: a rosbag2 directory of ``ros2``-profile MCAP files.

Everything that writes (the recorder, the analysis node's apex log through
:mod:`hop_ros.bag.recording`, ``bag recover``) goes through :class:`BagWriter` or, for a single
file, :class:`McapFileWriter`.

Crash safety: chunking is the mcap library's own (a chunk closes at ``chunk_size`` bytes); what
only we add is the age rule: a chunk whose first message is ``max_chunk_interval`` seconds old is
closed with ``Writer.flush()`` (checked on every write and on :meth:`BagWriter.poll`, which a
recorder calls from a timer so an idle topic does not keep a chunk open). The file is written
without a user-space buffer, so every closed chunk is in the OS's hands at once: a SIGKILL loses
at most the open chunk, and ``bag recover`` rebuilds the index of the rest. ``metadata.yaml`` is
written when the bag opens, on every split and on close; each file also carries rosbag2's
``rosbag2`` metadata record (at its start and, complete, at its end).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer

from hop_ros import __version__
from hop_ros.bag import metadata as md
from hop_ros.bag.errors import BagError
from hop_ros.bag.typesupport import (MessageType, first_field_is_header, full_type_name,
                                     header_stamp_ns, lookup)

COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}
DEFAULT_CHUNK_SIZE = 768 * 1024  # rosbag2's MCAP default
LIBRARY = f'hop_ros/{__version__} (mcap-python)'


def _check_options(compression: str, chunk_size: int, max_chunk_interval: float | None,
                   split_size: int | None, split_duration: float | None) -> None:
    if compression not in COMPRESSIONS:
        raise BagError(f'compression {compression!r}: expected one of {", ".join(COMPRESSIONS)}')
    if not isinstance(chunk_size, int) or chunk_size < 1024:
        raise BagError(f'chunk_size {chunk_size!r}: expected an integer >= 1024 bytes')
    if max_chunk_interval is not None and not max_chunk_interval > 0:
        raise BagError(f'max_chunk_interval {max_chunk_interval!r}: expected seconds > 0 or None')
    if split_size is not None and (not isinstance(split_size, int) or split_size < chunk_size):
        raise BagError(f'split_size {split_size!r}: expected None or an integer >= chunk_size '
                       f'({chunk_size} bytes)')
    if split_duration is not None and not split_duration > 0:
        raise BagError(f'split_duration {split_duration!r}: expected None or seconds > 0')


@dataclass
class _Channel:
    id: int
    count: int = 0


class _Unbuffered:
    """The file as the mcap writer sees it: every write goes straight to the OS.

    The mcap library wraps a raw file in a BufferedWriter, which would keep the tail of a closed
    chunk in this process (lost on SIGKILL). It writes whole records, so unbuffered writes are
    few: a chunk, its message indexes, a metadata record.
    """

    def __init__(self, raw) -> None:
        self._raw = raw
        self._position = raw.tell()  # only we write: no syscall to ask where we are

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            view = view[self._raw.write(view):]
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def fileno(self) -> int:
        return self._raw.fileno()

    def close(self) -> None:
        self._raw.close()


class McapFileWriter:
    """One ``ros2``-profile MCAP file with ``ros2msg`` schemas and ``cdr`` channels."""

    def __init__(self, path: str | os.PathLike, *, compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, max_chunk_interval: float | None = 1.0,
                 clock: Callable[[], float] = time.monotonic,
                 bag_metadata: Callable[[], md.BagMetadata] | None = None):
        _check_options(compression, chunk_size, max_chunk_interval, None, None)
        self.path = Path(path)
        try:
            # Never overwrite an existing file; no user-space buffer (see _Unbuffered).
            self._stream = _Unbuffered(open(self.path, 'xb', buffering=0))
        except FileExistsError:
            raise BagError(f'{self.path}: already exists (refusing to overwrite)') from None
        except OSError as exc:
            raise BagError(f'{self.path}: cannot create ({exc.strerror})') from None
        self._mcap = Writer(self._stream, chunk_size=chunk_size,
                            compression=COMPRESSIONS[compression])
        self._mcap.start(profile=Profile.ROS2, library=LIBRARY)
        self._interval = max_chunk_interval
        self._clock = clock
        self._open_chunk = False    # the open chunk holds a message
        self._chunk_opened = 0.0    # clock() when the open chunk got its first message
        self._schemas: dict[str, int] = {}
        self.channels: dict[str, _Channel] = {}
        self.message_count = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False
        # What the rosbag2 record says: the whole bag's metadata (a lone file's by default).
        self._bag_metadata = bag_metadata or self._own_metadata
        self._mcap.add_metadata(md.ROSBAG2_RECORD, md.rosbag2_record(self._bag_metadata()))

    def add_channel(self, topic: str, mtype: MessageType, qos_profiles: list[dict]) -> None:
        if topic in self.channels:
            return
        schema_id = self._schemas.get(mtype.name)
        if schema_id is None:
            schema_id = self._mcap.register_schema(
                mtype.name, SchemaEncoding.ROS2, mtype.definition.encode())
            self._schemas[mtype.name] = schema_id
        meta = {'offered_qos_profiles': md.qos_yaml(qos_profiles)}
        if mtype.type_hash:
            meta['topic_type_hash'] = mtype.type_hash
        channel_id = self._mcap.register_channel(topic, MessageEncoding.CDR, schema_id, meta)
        self.channels[topic] = _Channel(channel_id)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        channel = self.channels[topic]
        now = self._clock()
        if not self._open_chunk:
            self._chunk_opened = now
        before = self._stream.tell()
        self._mcap.add_message(channel.id, log_time_ns, data, publish_time_ns, channel.count)
        # The library closes a full chunk inside add_message (this message included): the
        # file then grew, and the next message opens a new chunk.
        self._open_chunk = self._stream.tell() == before
        channel.count += 1
        self.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        if self._open_chunk and self._interval is not None and \
                now - self._chunk_opened >= self._interval:
            self.flush()

    def poll(self) -> bool:
        """Close the open chunk if it is older than max_chunk_interval; True if one was closed."""
        if self._open_chunk and self._interval is not None and \
                self._clock() - self._chunk_opened >= self._interval:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS (survives a SIGKILL, not a power cut)."""
        if self.closed:
            return
        self._mcap.flush()
        self._open_chunk = False

    @property
    def size(self) -> int:
        """Bytes written so far, not counting the open chunk."""
        return self._stream.tell()

    @property
    def file_info(self) -> md.FileInfo:
        start = self.start_ns or 0
        return md.FileInfo(self.path.name, start, (self.end_ns or start) - start,
                           self.message_count)

    def _own_metadata(self) -> md.BagMetadata:
        return md.BagMetadata(files=[self.file_info])

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._mcap.flush()  # the last chunk before the final rosbag2 record, as rosbag2
            self._mcap.add_metadata(md.ROSBAG2_RECORD, md.rosbag2_record(self._bag_metadata()))
            self._mcap.finish()
            os.fsync(self._stream.fileno())
        finally:
            self._stream.close()


class BagWriter:
    """A rosbag2 bag directory: ``metadata.yaml`` plus ``<dir>_<n>.mcap`` files.

    ``split_size`` (bytes) and ``split_duration`` (seconds of log time) start a new file once the
    current one reaches them. ``publish_time_ns=None`` in :meth:`write` means "the header stamp
    if the type has a header, else the log time".
    """

    def __init__(self, path: str | os.PathLike, *, compression: str = 'zstd',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, max_chunk_interval: float | None = 1.0,
                 split_size: int | None = None, split_duration: float | None = None,
                 clock: Callable[[], float] = time.monotonic):
        _check_options(compression, chunk_size, max_chunk_interval, split_size, split_duration)
        self.path = Path(path)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagError(f'{self.path}: already exists and is not an empty directory '
                           '(choose a new bag name)')
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f'{self.path}: cannot create bag directory ({exc.strerror})') from None
        self._file_options = dict(compression=compression, chunk_size=chunk_size,
                                  max_chunk_interval=max_chunk_interval, clock=clock)
        self._split_size = split_size
        self._split_ns = None if split_duration is None else int(split_duration * 1e9)
        self._topics: dict[str, tuple[md.TopicInfo, MessageType]] = {}
        self._done_files: list[md.FileInfo] = []
        self._file = self._open_file()
        self.closed = False
        self._write_metadata()

    # -- topics and messages -------------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, qos_profiles: list[dict] | None = None, *,
                  definition: str | None = None, type_hash: str | None = None) -> None:
        """Declare a topic. ``definition``/``type_hash`` override the installed ones (recover)."""
        if self.closed:
            raise BagError(f'{self.path}: bag is closed')
        if name in self._topics:
            known = self._topics[name][0].type
            if full_type_name(type_name) != known:
                raise BagError(f'topic {name!r}: already recorded as {known}, not {type_name}')
            return
        if definition is None:
            mtype = lookup(type_name)
        else:
            mtype = MessageType(full_type_name(type_name), definition, type_hash or '',
                                first_field_is_header(definition))
        if type_hash is not None:
            mtype = MessageType(mtype.name, mtype.definition, type_hash, mtype.has_header)
        info = md.TopicInfo(name=name, type=mtype.name,
                            offered_qos_profiles=list(qos_profiles or []),
                            type_description_hash=mtype.type_hash)
        self._topics[name] = (info, mtype)
        self._file.add_channel(name, mtype, info.offered_qos_profiles)
        self._write_metadata()

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f'topic {topic!r}: not added to bag {self.path} (call add_topic first)')
        if self.closed:
            raise BagError(f'{self.path}: bag is closed')
        info, mtype = entry
        if publish_time_ns is None:
            stamp = header_stamp_ns(data) if mtype.has_header else None
            publish_time_ns = log_time_ns if stamp is None else stamp
        current = self._file
        if (self._split_size is not None and current.size >= self._split_size) or (
                self._split_ns is not None and current.start_ns is not None
                and log_time_ns - current.start_ns >= self._split_ns):
            current = self._split()
        current.write(topic, data, log_time_ns, publish_time_ns)
        info.message_count += 1

    def poll(self) -> None:
        """Close a chunk open longer than max_chunk_interval (call it from a timer)."""
        if not self.closed:
            self._file.poll()

    def flush(self) -> None:
        if not self.closed:
            self._file.flush()

    @property
    def message_count(self) -> int:
        return sum(info.message_count for info, _ in self._topics.values())

    def counts(self) -> dict[str, int]:
        return {name: info.message_count for name, (info, _) in self._topics.items()}

    # -- files ---------------------------------------------------------------------------------

    def _open_file(self) -> McapFileWriter:
        index = len(self._done_files)
        writer = McapFileWriter(self.path / f'{self.path.name}_{index}.mcap',
                                bag_metadata=self.metadata, **self._file_options)
        for name, (info, mtype) in self._topics.items():
            writer.add_channel(name, mtype, info.offered_qos_profiles)
        return writer

    def _split(self) -> McapFileWriter:
        self._file.close()
        self._done_files.append(self._file.file_info)
        self._file = self._open_file()
        self._write_metadata()
        return self._file

    def metadata(self) -> md.BagMetadata:
        files = list(self._done_files)
        current = getattr(self, '_file', None)  # None while the first file is being opened
        if current is not None and (not current.closed or not files
                                    or files[-1].path != current.path.name):
            files.append(current.file_info)
        return md.BagMetadata(topics=[info for info, _ in self._topics.values()], files=files)

    def _write_metadata(self) -> None:
        md.write_metadata(self.path, self.metadata())

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self._file.close()
        self._write_metadata()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
