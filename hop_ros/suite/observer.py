"""The runner's own ROS node: it watches a run and says when it is complete.

Everything it reads is durable (events, pairs, return map, the simulator's run description), so
it receives the whole run whenever it matches; it never steers the run (the simulator applies the
perturbation schedule itself). It also tells whether another run already uses the domain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from hop_ros.interfaces import (EVENT_QOS, EVENT_TOPIC, PAIRS_TOPIC, RETURN_MAP_FIELDS,
                                RETURN_MAP_TOPIC, RUN_INFO_READER_QOS, RUN_INFO_TOPIC, SIMULATOR,
                                STATE_TOPIC, SUITE_RUNNER)
from hop_ros.model.apex_pairs import ApexPairs, windowed_fit


@dataclass(frozen=True)
class Event:
    kind: str
    height: float
    stamp_ns: int


class RunObserver:
    """Collects events, pairs, the latest return-map estimate and the simulator's outcome."""

    def __init__(self, context, namespace: str) -> None:
        import rclpy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, String

        from hop_ros.nodes.common import profile

        self.node = rclpy.create_node(SUITE_RUNNER, context=context, namespace=namespace or None,
                                      start_parameter_services=False)
        self.events: list[Event] = []
        self.pairs: list[list[float]] = []
        self.estimate: dict[str, float] | None = None
        self.runs: dict[str, dict] = {}     # run_id -> latest description seen
        self.own_groups: set[int] = set()   # process groups of our children: whose runs are ours
        self._min_pairs, self._halfwidth = 0, 0.0
        self._own_pairs = ApexPairs()
        events = profile(EVENT_QOS)
        self.node.create_subscription(JointState, EVENT_TOPIC, self._on_event, events)
        self.node.create_subscription(Float64MultiArray, PAIRS_TOPIC, self._on_pair, events)
        self.node.create_subscription(Float64MultiArray, RETURN_MAP_TOPIC, self._on_map, events)
        self.node.create_subscription(String, RUN_INFO_TOPIC, self._on_run_info,
                                      profile(RUN_INFO_READER_QOS))

    def expect_fit(self, min_pairs: int, fit_halfwidth: float) -> None:
        """The analysis node's fit settings: when an estimate must follow a pair."""
        self._min_pairs, self._halfwidth = min_pairs, fit_halfwidth

    def _on_event(self, msg) -> None:
        if not msg.name or not msg.position:
            return
        stamp = msg.header.stamp
        event = Event(msg.name[0], float(msg.position[0]),
                      int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))
        self.events.append(event)
        try:
            self._own_pairs.add(event.kind, event.height, event.stamp_ns)
        except ValueError:
            pass

    def _on_pair(self, msg) -> None:
        self.pairs.append([float(v) for v in msg.data])

    def _on_map(self, msg) -> None:
        self.estimate = dict(zip(RETURN_MAP_FIELDS, (float(v) for v in msg.data)))

    def _on_run_info(self, msg) -> None:
        from hop_ros.nodes import run_info

        info = run_info.parse(msg)
        if info is not None:
            self.runs[info['run_id']] = info

    # -- what the runner asks -----------------------------------------------------------------

    def _own(self, info: dict) -> bool:
        return info.get('pgid') in self.own_groups

    def other_run(self) -> str | None:
        """Who else simulates in this domain and namespace: before our nodes start, any
        simulator; after, a run that is not ours and started before ours (the younger of two
        runs gives way, as the simulators themselves do)."""
        from hop_ros.nodes.run_info import is_older

        own = [info for info in self.runs.values() if self._own(info)]
        for info in self.runs.values():
            if not self._own(info) and (not own or is_older(info, own[0])):
                return f'{info.get("node", SIMULATOR)} (pid {info.get("pid", "?")})'
        if self.own_groups:
            return None
        node = self.node
        if SIMULATOR in self.nodes_up():
            return f'{node.get_namespace().rstrip("/")}/{SIMULATOR}'
        publishers = node.get_publishers_info_by_topic(node.resolve_topic_name(STATE_TOPIC))
        if publishers:
            return f'{publishers[0].node_namespace.rstrip("/")}/{publishers[0].node_name}'
        return None

    def nodes_up(self) -> set[str]:
        """The names of the nodes in our namespace that the graph shows (discovery may lag)."""
        node = self.node
        return {name for name, ns in node.get_node_names_and_namespaces()
                if ns == node.get_namespace()}

    def outcome(self) -> dict | None:
        """The simulator's final report (its run description's ``result``) once it ended."""
        for info in self.runs.values():
            if 'result' in info and self._own(info):
                return info
        return None

    def complete(self, hops: int) -> bool:
        """Every apex of the run analysed, the estimate after the last one (if one is due) in,
        and the simulator's final report received."""
        if self.outcome() is None or len(self.pairs) < hops:
            return False
        final = windowed_fit(self._own_pairs, self._min_pairs, self._halfwidth)
        if final is None:
            return True
        # The analysis node fits the same events with the same code, so its estimate after the
        # last pair is this one, bit for bit. Counting pairs received before it would not do:
        # pairs and estimates are two topics, and an executor may deliver them in either order.
        return self.estimate is not None and all(
            _same(self.estimate[f], float(getattr(final, f))) for f in RETURN_MAP_FIELDS)

    def apex_count(self) -> int:
        return sum(1 for e in self.events if e.kind == 'apex')


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def finite_or_none(x) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None
