"""analysis: the apex return map of the running hopper, live, and a bag of every apex.

Pairs consecutive events of ``hopper/apex_event`` (a release starts a chain), publishes each
pair on ``analysis/pairs`` and, once ``min_pairs`` perturbed pairs lie in the fit window, the
windowed fit on ``analysis/return_map`` (:mod:`hop_ros.model.apex_pairs`; field layouts in
msg_docs/). Everything it publishes follows from the events alone, never from wall time, so a
replayed bag gives the same pairs and estimates. With ``output`` it records ``hopper/apex`` and
``hopper/apex_event`` through the one recording path (:class:`hop_ros.bag.recording.Recording`),
the same bag layout as the recorder's.
"""

from __future__ import annotations

import math
import sys

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from hop_ros.model.apex_pairs import FIT_HALFWIDTH, MIN_PAIRS, ApexPairs, windowed_fit
from hop_ros.interfaces import (ANALYSIS, APEX_TOPIC, COMPRESSIONS, EVENT_KINDS, EVENT_QOS,
                                EVENT_TOPIC, PAIRS_TOPIC, RETURN_MAP_FIELDS, RETURN_MAP_TOPIC,
                                TOPIC_TYPES)
from hop_ros.nodes.common import (check_parameter_overrides, declare_float, declare_int,
                                  declare_string, profile, rcl_error, stamp_ns)

BAG_POLL_PERIOD = 0.5  # [s] wall time; only bounds how long a written apex waits in a chunk


class AnalysisNode(Node):
    """Forms apex pairs, fits the return map, and records the apexes (see module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(ANALYSIS, **kwargs)
        self._output = declare_string(
            self, 'output', '',
            "Bag directory to record hopper/apex and hopper/apex_event into ('' = no "
            'recording).', read_only=True)
        self._compression = declare_string(
            self, 'compression', 'zstd', 'Chunk compression of the bag.', choices=COMPRESSIONS,
            read_only=True)
        self._min_pairs = declare_int(
            self, 'min_pairs', MIN_PAIRS, 1, 100000,
            'Perturbed pairs (pairs starting at a release) inside the fit window needed before '
            'the return map is published.')
        self._fit_halfwidth = declare_float(
            self, 'fit_halfwidth', FIT_HALFWIDTH, 0.0, 0.5,
            'Only pairs with |y_n - yfix| <= this [m] enter the fit; the return map is only '
            'locally linear, and S is its slope at the fixed point (0 = use every pair).')
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._bag = None
        self._raw_subscriptions = []
        # Before the bag exists: a misspelt parameter must not leave an empty bag behind.
        check_parameter_overrides(self)

        self._pairs = ApexPairs()
        self._estimate = None
        self._ignored = 0

        events = profile(EVENT_QOS)
        self._pairs_pub = self.create_publisher(Float64MultiArray, PAIRS_TOPIC, events)
        self._map_pub = self.create_publisher(Float64MultiArray, RETURN_MAP_TOPIC, events)

        if self._output:
            # Imported here: the bag package (mcap) is only needed when recording.
            from hop_ros.bag.recording import Recording

            self._bag = Recording(self._output, namespace=self.get_namespace(),
                                  compression=self._compression)
            for topic in (APEX_TOPIC, EVENT_TOPIC):
                self._bag.add_topic(topic, TOPIC_TYPES[topic], EVENT_QOS)
            # Apexes are sparse: without this timer a chunk could stay open (unwritten) for a
            # long time, and a SIGKILL would lose it.
            self.create_timer(BAG_POLL_PERIOD, self._bag.poll)
            # Raw subscriptions: the bag gets the exact CDR bytes that were on the wire.
            self._raw_subscriptions = [
                (self.create_subscription(msg_type, topic, callback, events, raw=True), callback)
                for msg_type, topic, callback in ((Float64, APEX_TOPIC, self._on_raw_apex),
                                                  (JointState, EVENT_TOPIC, self._on_raw_event))]
            self.get_logger().info(f'recording {APEX_TOPIC} and {EVENT_TOPIC} to '
                                   f'{self._output}')
        else:
            self.create_subscription(JointState, EVENT_TOPIC, self._on_event, events)
        self.get_logger().info(
            f'ready: pairs from {EVENT_TOPIC}, min_pairs={self._min_pairs}, '
            f'fit_halfwidth={self._fit_halfwidth:g} m, '
            f'recording={self._output or "off"}')

    # --- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        # Ranges and read-only flags are enforced by the descriptors before this runs; what
        # is left is to take the new values (they apply from the next pair on).
        for p in params:
            if p.name == 'min_pairs':
                self._min_pairs = int(p.value)
            elif p.name == 'fit_halfwidth':
                self._fit_halfwidth = float(p.value)
        return SetParametersResult(successful=True)

    # --- recording --------------------------------------------------------------------------
    def _record(self, topic: str, data: bytes) -> None:
        if self._bag is not None:
            self._bag.write(topic, data)

    def _on_raw_apex(self, data: bytes) -> None:
        self._record(APEX_TOPIC, data)

    def _on_raw_event(self, data: bytes) -> None:
        self._record(EVENT_TOPIC, data)
        self._on_event(deserialize_message(bytes(data), JointState))

    def _take_delivered(self) -> None:
        """What DDS delivered but no callback has run for yet goes into the bag (and the pairs)
        before it closes: a stop signal ends the spin with such messages still queued."""
        try:
            for sub, callback in self._raw_subscriptions:
                with sub.handle:
                    while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                        callback(taken[0])
        except rcl_error() as exc:
            # A context already shut down: what the callbacks wrote is still closed properly.
            self.get_logger().warning(f'messages still queued at the stop not taken: {exc}')

    # --- pairs and fit ---------------------------------------------------------------------
    def _on_event(self, msg: JointState) -> None:
        kind = msg.name[0] if len(msg.name) else ''
        height = float(msg.position[0]) if len(msg.position) else math.nan
        if kind not in EVENT_KINDS or not math.isfinite(height):
            self._ignored += 1
            self.get_logger().warning(
                f"ignored apex event name={list(msg.name)!r} position={list(msg.position)!r}: "
                f"expected name ['apex'] or ['release'] and one finite height",
                throttle_duration_sec=5.0)
            return
        ns = stamp_ns(msg.header.stamp)
        if self._pairs.last_stamp_ns is not None and ns < self._pairs.last_stamp_ns:
            self.get_logger().warning('apex event stamp went backwards: starting a new chain')
        pair = self._pairs.add(kind, height, ns)
        if pair is None:
            return
        self._pairs_pub.publish(Float64MultiArray(data=[pair[0], pair[1]]))
        estimate = self.estimate()
        if estimate is not None:
            self._estimate = estimate
            self._map_pub.publish(Float64MultiArray(
                data=[float(getattr(estimate, f)) for f in RETURN_MAP_FIELDS]))

    def estimate(self):
        """The current fit, or None while fewer than min_pairs perturbed pairs are in window."""
        return windowed_fit(self._pairs, self._min_pairs, self._fit_halfwidth)

    @property
    def pairs(self) -> list[tuple[float, float]]:
        return list(zip(self._pairs.y_n, self._pairs.y_next))

    def destroy_node(self) -> None:
        # Close the bag first: a bag is only complete (summary, metadata.yaml) once closed.
        self.close_bag()
        super().destroy_node()

    def close_bag(self) -> None:
        if self._bag is not None:
            self._take_delivered()
        bag, self._bag = self._bag, None
        if bag is not None:
            bag.close()
            self.get_logger().info(f'bag closed: {self._output}')


def main(args=None) -> int:
    from hop_ros.nodes.common import run_node

    # Ctrl-C/SIGTERM end the spin; destroy_node() then closes the bag.
    return run_node(AnalysisNode, args, name=ANALYSIS)


if __name__ == '__main__':
    sys.exit(main())
