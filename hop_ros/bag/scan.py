"""One MCAP file, record by record, as far as it can be read: what ``bag info`` verifies, what
``bag recover`` copies and what the player plays when a file is damaged.

A file is checked cheaply at both ends (:func:`check_file`); its chunks are verified with the
mcap library's own chunk reader and CRC check (:func:`verify_chunks`). :class:`FileScan` streams
every message of every intact chunk: through the chunk index when the summary is readable,
else front to back, where a record whose framing is destroyed is skipped by searching for the
next chunk that parses and passes its CRC (resync). A damaged chunk loses its own messages and
nothing else.
"""

from __future__ import annotations

import io
import mmap
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Metadata,
                          Schema)
from mcap.stream_reader import MAGIC_SIZE, StreamReader, breakup_chunk
from mcap.summary import Summary

from hop_ros.bag.errors import BagError

MCAP_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_RECORD = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, summary_offset_start, crc
_RECORD_HEAD = 1 + 8                # opcode, length
# Chunk record fields before its compression string: start, end, uncompressed size, crc.
_CHUNK_FIXED = struct.Struct('<QQQII')
_COMPRESSIONS = ('', 'zstd', 'lz4')
_KNOWN_OPCODES = frozenset(int(o) for o in Opcode)


def describe_error(exc: BaseException) -> str:
    """A short, user-facing description of why a file could not be read further."""
    text = str(exc).strip().splitlines()
    name = type(exc).__name__
    if name == 'EndOfFile' or (name == 'error' and 'unpack requires' in str(exc)):
        return 'file ends in the middle of a record'
    return f'{name}: {text[0][:120]}' if text else name


def summary_topics(summary: Summary) -> list[tuple[Schema | None, Channel, int]]:
    """(schema, channel, message count) of every channel in an MCAP summary."""
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    return [(summary.schemas.get(c.schema_id), c, counts.get(c.id, 0))
            for c in summary.channels.values()]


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


def read_summary(path: Path) -> Summary | None:
    """The summary of a complete file (None if it has none); BagError if it is damaged."""
    with open(path, 'rb') as fh:
        try:
            return SeekingReader(fh).get_summary()
        except Exception as exc:  # noqa: BLE001 - any parse failure is a damaged summary
            raise BagError(f'{path}: damaged summary ({describe_error(exc)})') from None


@dataclass(frozen=True)
class DamagedChunk:
    """A chunk (or a stretch of bytes where one should be) that could not be read."""

    number: int             # 1-based, in file order
    total: int | None       # chunks in the file, when the index says
    offset: int             # byte where it starts
    problem: str

    def text(self) -> str:
        of = f' of {self.total}' if self.total else ''
        return f'chunk {self.number}{of} (byte {self.offset}) is damaged ({self.problem})'

    def describe(self, path: Path, full: bool = False) -> str:
        return f'{path if full else path.name}: {self.text()}'


def _chunk_at(fh, offset: int, length: int | None = None) -> Chunk:
    """The Chunk record at ``offset`` (ValueError if no chunk record starts there)."""
    fh.seek(offset)
    head = fh.read(_RECORD_HEAD)
    if len(head) < _RECORD_HEAD:
        raise ValueError('file ends in the middle of a record')
    opcode, body = struct.unpack('<BQ', head)
    if opcode != Opcode.CHUNK:
        raise ValueError(f'no chunk record here (opcode {opcode:#04x})')
    if length is not None and body + _RECORD_HEAD != length:
        raise ValueError(f'chunk record length {body + _RECORD_HEAD}, its index says {length}')
    return Chunk.read(ReadDataStream(fh))


def chunk_records(chunk: Chunk) -> list:
    """The records inside a chunk, its CRC checked (the mcap library's own reader)."""
    return breakup_chunk(chunk, validate_crc=True)


def _ordered_indexes(summary: Summary) -> list[ChunkIndex]:
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def verify_chunks(path: Path, summary: Summary) -> list[DamagedChunk]:
    """Every chunk of a complete file read and CRC-checked; the damaged ones."""
    indexes = _ordered_indexes(summary)
    damaged = []
    with open(path, 'rb') as fh:
        for number, index in enumerate(indexes, 1):
            try:
                chunk_records(_chunk_at(fh, index.chunk_start_offset, index.chunk_length))
            except Exception as exc:  # noqa: BLE001 - whatever fails, the chunk is unreadable
                damaged.append(DamagedChunk(number, len(indexes), index.chunk_start_offset,
                                            describe_error(exc)))
    return damaged


@dataclass
class FileScan:
    """Streams every readable message of a possibly damaged file.

    ``problem`` says why the file needed a scan ('' if it did not); ``damaged`` lists what was
    skipped; ``good_bytes`` is where the readable part ends; ``metadata`` holds the file's
    Metadata records (the ``rosbag2`` one among them).
    """

    path: Path
    problem: str = ''
    good_bytes: int = 0
    message_count: int = 0
    damaged: list[DamagedChunk] = field(default_factory=list)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    skipped_unknown_channel: int = 0

    def records(self) -> Iterator[tuple[Schema, Channel, Message]]:
        """(schema, channel, message) of every intact chunk (and unchunked message), in file
        order."""
        summary = None
        check = check_file(self.path)
        if check.complete:
            try:
                summary = read_summary(self.path)
            except BagError as exc:
                self.problem = str(exc).split(': ', 1)[-1]
        else:
            self.problem = check.problem
        if summary is not None and summary.chunk_indexes:
            yield from self._indexed(summary)
        else:
            yield from self._sequential()

    # -- through the chunk index ---------------------------------------------------------------

    def _indexed(self, summary: Summary) -> Iterator[tuple[Schema, Channel, Message]]:
        self.schemas.update(summary.schemas)
        self.channels.update(summary.channels)
        indexes = _ordered_indexes(summary)
        with open(self.path, 'rb') as fh:
            for number, index in enumerate(indexes, 1):
                try:
                    records = chunk_records(_chunk_at(fh, index.chunk_start_offset,
                                                      index.chunk_length))
                except Exception as exc:  # noqa: BLE001 - the chunk is lost, not the file
                    self.damaged.append(DamagedChunk(number, len(indexes),
                                                     index.chunk_start_offset,
                                                     describe_error(exc)))
                    continue
                yield from self._emit(records)
        self.good_bytes = self.path.stat().st_size
        with open(self.path, 'rb') as fh:
            try:
                self.metadata = list(SeekingReader(fh).iter_metadata())
            except Exception:  # noqa: BLE001 - metadata records are a nicety here
                pass

    # -- front to back, resyncing on the next intact chunk -------------------------------------

    def _sequential(self) -> Iterator[tuple[Schema, Channel, Message]]:
        size = self.path.stat().st_size
        chunks_seen = 0
        with open(self.path, 'rb') as fh, \
                mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
            pos = MAGIC_SIZE
            self.good_bytes = pos
            while pos < size:
                fh.seek(pos)
                try:
                    opcode, body = struct.unpack_from('<BQ', mm, pos)
                except struct.error:
                    self.problem = self.problem or 'file ends in the middle of a record'
                    return
                end = pos + _RECORD_HEAD + body
                if opcode not in _KNOWN_OPCODES or end > size:
                    found = _next_chunk(mm, pos + 1, size)
                    if found is None:
                        if opcode in _KNOWN_OPCODES:  # a record cut off by the end of file
                            self.problem = self.problem or 'file ends in the middle of a record'
                        else:
                            self._lost(chunks_seen + 1, pos, 'unreadable bytes to the end')
                        return
                    self._lost(chunks_seen + 1, pos,
                               f'record framing destroyed; {found - pos} bytes skipped')
                    chunks_seen += 1
                    pos = found
                    continue
                if opcode == Opcode.CHUNK:
                    chunks_seen += 1
                    try:
                        records = chunk_records(_chunk_at(fh, pos))
                    except Exception as exc:  # noqa: BLE001 - the chunk is lost, not the file
                        self._lost(chunks_seen, pos, describe_error(exc))
                        found = _next_chunk(mm, pos + 1, size)
                        if found is None:
                            return
                        # A chunk whose length is intact ends where the next record starts.
                        pos = end if _plausible_record(mm, end, size) else found
                        continue
                    yield from self._emit(records)
                else:
                    try:
                        record = next(StreamReader(fh, skip_magic=True, emit_chunks=True).records)
                    except Exception as exc:  # noqa: BLE001
                        self._lost(chunks_seen + 1, pos, describe_error(exc))
                        found = _next_chunk(mm, pos + 1, size)
                        if found is None:
                            return
                        pos = found
                        continue
                    if isinstance(record, (DataEnd, Footer)):
                        # The data section is over: every chunk has been read, and the summary
                        # repeats what the chunks defined.
                        self.good_bytes = end
                        return
                    yield from self._emit([record])
                pos = end
                self.good_bytes = pos

    def _lost(self, number: int, offset: int, problem: str) -> None:
        self.damaged.append(DamagedChunk(number, None, offset, problem))

    def _emit(self, records) -> Iterator[tuple[Schema, Channel, Message]]:
        for record in records:
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Metadata):
                self.metadata.append(record)
            elif isinstance(record, Message):
                channel = self.channels.get(record.channel_id)
                schema = self.schemas.get(channel.schema_id) if channel else None
                if channel is None or schema is None:
                    # Its channel was defined in a damaged chunk: the message cannot be named.
                    self.skipped_unknown_channel += 1
                    continue
                self.message_count += 1
                yield schema, channel, record

    def summary_line(self) -> str:
        """One line on what was lost ('' if nothing), without the file's name."""
        parts = [d.text() for d in self.damaged]
        if self.skipped_unknown_channel:
            parts.append(f'{self.skipped_unknown_channel} messages on channels defined in a '
                         'damaged chunk')
        return '; '.join(parts)


def _plausible_record(mm, pos: int, size: int) -> bool:
    if pos + _RECORD_HEAD > size:
        return pos == size
    opcode, body = struct.unpack_from('<BQ', mm, pos)
    return opcode in _KNOWN_OPCODES and pos + _RECORD_HEAD + body <= size


def _next_chunk(mm, start: int, size: int) -> int | None:
    """Offset of the next chunk record at or after ``start`` that parses and passes its CRC."""
    pos = start
    while True:
        pos = mm.find(b'\x06', pos, size)
        if pos < 0:
            return None
        if _is_chunk(mm, pos, size):
            return pos
        pos += 1


def _is_chunk(mm, pos: int, size: int) -> bool:
    fixed = pos + _RECORD_HEAD + _CHUNK_FIXED.size
    if fixed > size:
        return False
    body = struct.unpack_from('<Q', mm, pos + 1)[0]
    if pos + _RECORD_HEAD + body > size:
        return False
    start, end, usize, _crc, clen = _CHUNK_FIXED.unpack_from(mm, pos + _RECORD_HEAD)
    if start > end or usize > 1 << 36 or clen > 4 or fixed + clen + 8 > size:
        return False
    if bytes(mm[fixed:fixed + clen]).decode('ascii', 'replace') not in _COMPRESSIONS:
        return False
    data_len = struct.unpack_from('<Q', mm, fixed + clen)[0]
    if _CHUNK_FIXED.size + clen + 8 + data_len != body:
        return False
    try:
        stream = io.BytesIO(mm[pos + _RECORD_HEAD:pos + _RECORD_HEAD + body])
        chunk_records(Chunk.read(ReadDataStream(stream)))
    except Exception:  # noqa: BLE001 - not a chunk after all
        return False
    return True
