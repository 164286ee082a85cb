"""activation_pattern: replays an activation pattern on the simulation clock, a step ahead.

A(t) is the pattern at its pattern time s(t) (:class:`hop_ros.model.trigger.PatternClock`): the
``trigger`` restarts it at every apex (the paper), sets it at every touch-down, or runs it as a
free clock with the nominal period; a release restarts it for every trigger. t is the simulation
time of a step, from the ``hopper/state`` stamps, never the wall clock.

The value for step k+1 goes out on ``muscle/activation_stamped`` as soon as state k arrives (a
whole round trip before the actuator needs it), and on ``muscle/activation`` when it changes.
With ``lead_steps`` N > 1 the values up to step k+N go out too, computed with the events known
so far and re-sent when a later event changes them: a realtime actuator, which cannot wait,
still has the value for its state when this node falls behind. Such a node takes the newest
state only, so it never falls further behind than one state's work.
The next apex or touch-down up to step k+N-1 is predicted with the simulator's own closed-form
step (:func:`hop_ros.model.hopper.hold_step`, step after step from state k: bit for bit, as in
flight the motion does not depend on the force); the simulator's ``hopper/apex_event`` confirms
apexes and announces releases, and ``hopper/run_info`` gives the control period.
Timing details and fallbacks: msg_docs/muscle_activation_stamped.md.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from pathlib import Path

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from hop_ros.model.activation import Pattern, load_pattern
from hop_ros.model.errors import ModelInputError
from hop_ros.model.hopper import APEX, TOUCHDOWN, hold_step, on_ground
from hop_ros.model.muscle import LAWS
from hop_ros.model.trigger import TRIGGERS, PatternClock
from hop_ros.interfaces import (ACTIVATION_JOINT, ACTIVATION_STAMPED_QOS,
                                ACTIVATION_STAMPED_TOPIC, ACTIVATION_TOPIC,
                                APEX_EVENT, COMMAND_QOS, EVENT_QOS, EVENT_TOPIC, HOPPER_JOINT,
                                LATEST_ONLY_QOS, MAX_LEAD_STEPS, RELEASE_EVENT, RUN_INFO_READER_QOS,
                                RUN_INFO_TOPIC, STATE_QOS, STATE_TOPIC)
from hop_ros.nodes import run_info
from hop_ros.nodes.common import (StartupError, changed_values, choice_error, declare_int,
                                  declare_string, profile, stamp_ns)
from hop_ros.nodes.model_params import declare_model_params
from hop_ros.paths import pattern_path

KEEP = MAX_LEAD_STEPS + 16   # published values remembered (steps)
KEEP_EVENTS = 8     # events remembered (to re-time a pattern set at runtime)
TOUCHDOWN_EVENT = 'touchdown'
# Events a flight step's look-ahead finds (hold_step's codes), by the clock's names.
PREDICTED = {APEX: APEX_EVENT, TOUCHDOWN: TOUCHDOWN_EVENT}


class ActivationPatternNode(Node):

    def __init__(self, **kwargs):
        super().__init__('activation_pattern', **kwargs)
        self._fl = declare_string(self, 'fl_model', 'hill',
                                  'Fl of the committed pattern used when pattern_file is empty.',
                                  choices=LAWS)
        self._fv = declare_string(self, 'fv_model', 'hill',
                                  'Fv of the committed pattern used when pattern_file is empty.',
                                  choices=LAWS)
        path = declare_string(self, 'pattern_file', '',
                              'Pattern YAML to replay; empty = the committed GA-optimal pattern '
                              'config/patterns/<fl_model>_<fv_model>.yaml.')
        self._trigger = declare_string(
            self, 'trigger', 'apex',
            'What restarts the pattern: apex (the paper), touchdown (the stance always sees the '
            'same stretch), or clock (a free clock with the nominal cycle period).',
            choices=TRIGGERS, read_only=True)
        self._lead = declare_int(
            self, 'lead_steps', 1, 1, MAX_LEAD_STEPS,
            'How many steps ahead of the latest state the stamped activation is published. 1 '
            'is exact (lockstep); N > 1 also sends the values up to N steps ahead, with the '
            'events known so far, and re-sends those a later event changes (realtime).',
            read_only=True)
        # The simulator's physics, for the event prediction (the same params_file and values).
        self._params = declare_model_params(self, read_only=True)
        self._p, self._L0 = self._params.as_array(), self._params.L0
        try:
            self._pattern = self._load(path, self._fl, self._fv)
            self._pattern_clock = PatternClock.for_pattern(self._pattern, self._trigger,
                                                   params=self._params)
        except ModelInputError as exc:
            raise StartupError(str(exc)) from None
        # A pattern validated by _validate_parameters, taken by _apply_parameters.
        self._candidate: Pattern | None = None
        self._ev = np.empty((4, 4))
        hold_step(1.1, 0.0, 0.0, 1e-3, self._p, self._ev)   # compile/load now

        self._ts_ns: int | None = None
        self._ts_announced = False   # from hopper/run_info, else inferred from the stamps
        self._last_state_ns: int | None = None
        # The flight predicted so far: its states by step stamp, from the latest state on.
        self._flight: OrderedDict[int, tuple[float, float]] = OrderedDict()
        self._flight_open = False    # False once the flight's next event is predicted
        self._release_ns: int | None = None
        self._looked_ahead_ns: int | None = None   # the latest state whose step was predicted
        self._top_ns: int | None = None            # the furthest step published ahead
        self._published: OrderedDict[int, float] = OrderedDict()
        self._last_plain: float | None = None
        # The events the clock was given (kind, time, applies from), to re-time a new pattern.
        self._events: list[tuple[str, float, float]] = []
        self._warned_unpredicted = False

        self._stamped_msg = JointState(name=[ACTIVATION_JOINT], position=[0.0])
        self._pub = self.create_publisher(Float64, ACTIVATION_TOPIC, profile(COMMAND_QOS))
        self._stamped_pub = self.create_publisher(JointState, ACTIVATION_STAMPED_TOPIC,
                                                  profile(ACTIVATION_STAMPED_QOS))
        # In this order: rclpy's executor takes what is waiting in the order of creation, and
        # the control period and an event belong before the state that follows them.
        self.create_subscription(String, RUN_INFO_TOPIC, self._on_run_info,
                                 profile(RUN_INFO_READER_QOS))
        self.create_subscription(JointState, EVENT_TOPIC, self._on_event, profile(EVENT_QOS))
        # With a lead, the values of the steps a slow node skips went out with an earlier
        # state's lead; a lead of 1 must see every state.
        state_qos = STATE_QOS if self._lead == 1 else LATEST_ONLY_QOS
        self.create_subscription(JointState, STATE_TOPIC, self._on_state, profile(state_qos))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info(f'replaying {self._describe()}')

    # -- parameters -------------------------------------------------------------------------

    @staticmethod
    def _load(path: str, fl: str, fv: str) -> Pattern:
        for name, value in (('fl_model', fl), ('fv_model', fv)):
            error = choice_error(name, value, LAWS)
            if error:
                raise ModelInputError(error)
        return load_pattern(Path(path) if path else pattern_path(fl, fv))

    def _describe(self) -> str:
        p = self._pattern
        return (f'pattern for M[{p.fl},{p.fv}] ({len(p.activation)} genes, '
                f'{p.grid_step * 1e3:g} ms grid)')

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = changed_values(params)
        if {'pattern_file', 'fl_model', 'fv_model'} & set(values):
            current = {n: self.get_parameter(n).value
                       for n in ('pattern_file', 'fl_model', 'fv_model')}
            current.update(values)
            try:
                self._candidate = self._load(current['pattern_file'], current['fl_model'],
                                             current['fv_model'])
            except ModelInputError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        candidate = self._candidate
        if candidate is not None:
            self._pattern, self._candidate = candidate, None
            self._pattern_clock = PatternClock.for_pattern(candidate, self._trigger,
                                                           params=self._params)
            for event in self._events:
                self._pattern_clock.event(*event)
            if self._last_state_ns is not None:
                self._republish_from(self._last_state_ns + (self._ts_ns or 0) + 1)
            self.get_logger().info(f'now replaying {self._describe()}')

    # -- the simulation clock ---------------------------------------------------------------

    def _time(self, ns: int) -> float:
        """Simulation time of a stamp: k * Ts exactly as the simulator computes it."""
        if self._ts_ns and ns % self._ts_ns == 0:
            return (ns // self._ts_ns) * (self._ts_ns / 1e9)
        return ns / 1e9

    def _event(self, kind: str, t: float, applies_from: float) -> bool:
        """Give the clock an event; True if it moved the pattern (a new, relevant event)."""
        self._events = (self._events + [(kind, t, applies_from)])[-KEEP_EVENTS:]
        return self._pattern_clock.event(kind, t, applies_from)

    # -- callbacks --------------------------------------------------------------------------

    def _on_state(self, msg: JointState) -> None:
        i = msg.name.index(HOPPER_JOINT) if HOPPER_JOINT in msg.name else 0
        if len(msg.position) <= i or len(msg.velocity) <= i:
            return
        ns = stamp_ns(msg.header.stamp)
        last = self._last_state_ns
        if not self._ts_announced and last is not None and ns > last and \
                (self._ts_ns is None or ns - last < self._ts_ns):
            self._ts_ns = ns - last
        self._last_state_ns = ns
        if ns not in self._published:
            self._publish(ns)
        ts = self._ts_ns
        if ts is None:
            self._publish_level(self._value(ns))
            return
        if self._looked_ahead_ns is None or ns > self._looked_ahead_ns:
            # Once per state (a re-sent probe state is not news).
            self._looked_ahead_ns = ns
            if self._predict(ns, float(msg.position[i]), float(msg.velocity[i])):
                self._republish_from(ns + ts)
        top = ns + self._lead * ts
        start = ns + ts if self._top_ns is None else max(ns + ts, self._top_ns + ts)
        for key in range(start, top + 1, ts):
            self._publish(key)
        self._top_ns = max(top, self._top_ns or top)
        self._publish_level(self._value(ns + ts))

    def _on_run_info(self, msg: String) -> None:
        info = run_info.parse(msg)
        period = info.get('control_period') if info else None
        if isinstance(period, (int, float)) and math.isfinite(period) and period > 0:
            self._ts_ns, self._ts_announced = round(period * 1e9), True

    def _on_event(self, msg: JointState) -> None:
        if not msg.name or not msg.position:
            return
        ns = stamp_ns(msg.header.stamp)
        if msg.name[0] == RELEASE_EVENT:
            t = self._time(ns)
            # The clock forgets what was predicted past the release; so does the flight.
            self._release_ns = ns if self._release_ns is None else max(ns, self._release_ns)
            self._flight.clear()
            self._event(RELEASE_EVENT, t, t)
            self._republish_from(ns)   # pre-reset values that went out already: correct them
        elif msg.name[0] == APEX_EVENT:
            ts = self._ts_ns or 1
            # Predicted from the state already (counted once) unless this is news.
            if not self._event(APEX_EVENT, ns / 1e9, self._time((ns // ts + 1) * ts)):
                return
            self._republish_from((ns // ts + 1) * ts)
            if not self._warned_unpredicted:
                self._warned_unpredicted = True
                self.get_logger().warning(
                    f'apex at t = {ns / 1e9:.9f} s was not predicted from state and force: is '
                    f'params_file the same as the simulator\'s? Adopting the announced apex '
                    f'(ns resolution)')

    def _predict(self, ns: int, y: float, v: float) -> bool:
        """The flight's next event in steps k .. k+N-1, from state k (and the states predicted
        after it in the same flight); True if it moved the pattern (from the step after it)."""
        flight, ts = self._flight, self._ts_ns
        if on_ground(y, v, self._L0):
            flight.clear()
            return False
        if flight.get(ns) != (y, v):
            # Not the flight predicted so far (a take-off, a release, a state skipped to).
            flight.clear()
            flight[ns] = (y, v)
            self._flight_open = True
        while next(iter(flight)) < ns:
            flight.popitem(last=False)
        end = ns + (self._lead - 1) * ts
        if self._release_ns is not None and ns < self._release_ns:
            end = min(end, self._release_ns - ts)   # the flight ends at the release
        moved = False
        step = next(reversed(flight))
        while self._flight_open and step <= end:
            # In flight a step up to its apex or touch-down does not depend on the force:
            # hold_step with any force yields the simulator's states and event times bit for
            # bit. (An apex after a take-off inside one step would need a hop under g*Ts^2/2
            # high; the announced event covers it.)
            y1, v1, n = hold_step(*flight[step], 0.0, ts / 1e9, self._p, self._ev)
            for j in range(n):
                kind = PREDICTED.get(int(self._ev[j, 0]))
                if kind is not None:
                    moved |= self._event(kind, self._time(step) + float(self._ev[j, 1]),
                                         self._time(step + ts))
                    # Predicted no further: after a touch-down the force decides, and after
                    # an apex a release may follow.
                    self._flight_open = False
                    break
            step += ts
            if self._flight_open:
                flight[step] = (float(y1), float(v1))
        return moved

    def _republish_from(self, ns: int) -> None:
        """Re-send the values already published for step ``ns`` on that an event changed."""
        for key in [k for k in self._published if k >= ns]:
            if self._value(key) != self._published[key]:
                self._publish(key)

    def _value(self, ns: int) -> float:
        return self._pattern_clock.activation(self._time(ns))

    def _publish(self, ns: int) -> None:
        a = self._value(ns)
        _remember(self._published, ns, a)
        msg = self._stamped_msg   # reused: publish serialises at once
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        msg.position[0] = a
        self._stamped_pub.publish(msg)

    def _publish_level(self, a: float) -> None:
        """muscle/activation: the level for the coming step, sent when it changes (the exact
        per-step values, also those ahead, are on the stamped topic and in muscle/force)."""
        if a != self._last_plain:
            self._last_plain = a
            self._pub.publish(Float64(data=a))


def _remember(store: OrderedDict, key, value) -> None:
    store[key] = value
    store.move_to_end(key)
    while len(store) > KEEP:
        store.popitem(last=False)


def main(args=None):
    import sys

    from hop_ros.nodes.common import run_node
    sys.exit(run_node(ActivationPatternNode, args, name='activation_pattern'))


if __name__ == '__main__':
    main()
