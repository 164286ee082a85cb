"""Which samples of a topic a recorder already has, when writers reach it through two readers.

A durable writer that appears after a volatile one of the same topic gets a reader of its own
(hop_ros.nodes.recorder), so its live samples arrive twice: once through each reader. A sample
is known by its writer's GID and sequence number, from rclpy's MessageInfo; Jazzy's rclpy gives
no GID, and there a sample is known by source timestamp, sequence number and a hash of its bytes
among the topic's recent ones.
"""

from __future__ import annotations

import bisect
from collections import deque

from hop_ros.interfaces import EVENT_QOS


class WriterSeqs:
    """Sequence numbers already recorded from one writer, as sorted [lo, hi] intervals.

    Each reader delivers a writer's samples in order, so the set stays one interval per
    reader-and-gap; old gaps are merged away beyond MAX_INTERVALS (their samples are long gone
    from any writer history that could replay them).
    """

    MAX_INTERVALS = 64

    def __init__(self) -> None:
        self.lo: list[int] = []
        self.hi: list[int] = []

    def add(self, seq: int) -> bool:
        """Record ``seq``; False if it was recorded before."""
        lo, hi = self.lo, self.hi
        if hi and hi[-1] + 1 == seq:      # the common case: the next one
            hi[-1] = seq
            return True
        i = bisect.bisect_right(lo, seq) - 1
        if i >= 0 and seq <= hi[i]:
            return False
        if i >= 0 and hi[i] + 1 == seq:
            hi[i] = seq
        elif i + 1 < len(lo) and lo[i + 1] == seq + 1:
            lo[i + 1] = seq
            i += 1
        else:
            lo.insert(i + 1, seq)
            hi.insert(i + 1, seq)
            i += 1
        if i + 1 < len(lo) and hi[i] + 1 >= lo[i + 1]:   # close a gap
            hi[i] = hi.pop(i + 1)
            lo.pop(i + 1)
        if i > 0 and hi[i - 1] + 1 >= lo[i]:
            hi[i - 1] = hi.pop(i)
            lo.pop(i)
        if len(lo) > self.MAX_INTERVALS:
            hi[0] = hi.pop(1)
            lo.pop(1)
        return True


class RecentSamples:
    """The last SIZE samples of a topic, known by source timestamp, sequence number and a hash of
    the bytes: what tells a sample delivered twice apart when the RMW gives no writer GID (Jazzy).

    A duplicate is a writer's sample that one reader got live and the other as history, so
    it comes within one writer history (EVENT_QOS's depth) of the first copy.
    """

    SIZE = 4 * EVENT_QOS.depth

    def __init__(self) -> None:
        self._keys: set = set()
        self._order: deque = deque()

    def add(self, key) -> bool:
        """Record ``key``; False if it is among the recent ones."""
        if key in self._keys:
            return False
        self._keys.add(key)
        self._order.append(key)
        if len(self._order) > self.SIZE:
            self._keys.discard(self._order.popleft())
        return True


class Samples:
    """What one topic's recording already holds."""

    def __init__(self) -> None:
        self._writers: dict[bytes, WriterSeqs] = {}
        self._recent = RecentSamples()

    def first_time(self, data: bytes, info: dict) -> bool:
        """Whether the sample (``take_message``'s bytes and MessageInfo) is new; note it."""
        seq = info.get('publication_sequence_number')
        if seq is None:
            return True                   # an RMW that numbers nothing: nothing to match on
        gid = info.get('publisher_gid')
        if gid:
            key = bytes(gid['data'])
            writer = self._writers.get(key)
            if writer is None:
                writer = self._writers[key] = WriterSeqs()
            return writer.add(seq)
        return self._recent.add((info.get('source_timestamp'), seq, hash(data)))
