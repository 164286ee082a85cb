"""Damaging bags the way disks and copies do: bytes flipped inside one chunk, a cut-off end."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import SeekingReader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk


def chunk_messages(path: Path) -> list[list[tuple[int, bytes]]]:
    """Per chunk of an intact file, in file order: its (channel id, data) pairs."""
    out = []
    with open(path, 'rb') as fh:
        summary = SeekingReader(fh).get_summary()
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            fh.seek(index.chunk_start_offset + 1 + 8)
            from mcap.data_stream import ReadDataStream
            chunk = Chunk.read(ReadDataStream(fh))
            out.append([(r.channel_id, r.data) for r in breakup_chunk(chunk)
                        if isinstance(r, Message)])
    return out


def chunk_spans(path: Path) -> list[tuple[int, int]]:
    """(start offset, length) of every chunk record of an intact file, in file order."""
    with open(path, 'rb') as fh:
        summary = SeekingReader(fh).get_summary()
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


def flip(path: Path, offset: int, count: int = 64) -> None:
    """Invert ``count`` bytes at ``offset`` (what a bad sector or a bit-rotting copy does)."""
    data = bytearray(path.read_bytes())
    for i in range(offset, offset + count):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def flip_inside_chunk(path: Path, chunk: int, count: int = 64, where: str = 'data') -> None:
    """Flip ``count`` bytes inside chunk number ``chunk`` (0-based, file order).

    where='data': in the middle of its compressed payload; 'header': over its record header
    (opcode, length and time fields), which breaks the record framing itself.
    """
    start, length = chunk_spans(path)[chunk]
    offset = start + length // 2 - count // 2 if where == 'data' else start
    flip(path, offset, count)


def cut_summary(path: Path) -> None:
    """Drop everything after the last chunk's message indexes (footer, summary): a killed writer."""
    spans = chunk_spans(path)
    start, length = spans[-1]
    data = path.read_bytes()
    path.write_bytes(data[:start + length])
