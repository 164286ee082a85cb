"""simulator: the hopper's mechanics, one control period at a time, fed by an actuator's force.

Each step k covers [t_k, t_k + Ts) with t_k = k * Ts computed from the integer k (stamps carry
the integer k * Ts_ns, so nothing drifts). The muscle force F_k that answers ``hopper/state`` k
(``muscle/force`` with the same stamp) is held over the period and integrated with
:func:`hop_ros.model.hopper.hold_step` -- the closed-form step of the core's sampled-control mode
(:func:`hop_ros.model.hopper.sampled_hops_kernel`). Because that step is exact (the acceleration
is piecewise constant), there is no internal integration step to choose: the control period is
the only time step, and no ``integration_step`` parameter is declared.

Per step, in this order: ``hopper/apex_event`` (+ ``hopper/apex``) for every apex inside the
step, the ``release`` event if a reset is applied at the new boundary, ``hopper/state`` k+1
(effort: the ground force the held F_k transmits at t_{k+1}, 0 in flight), then ``/clock`` =
t_{k+1} (after the state, to keep it off the critical path; only while /clock has subscribers).

Modes (read-only parameter ``mode``):

* ``lockstep`` -- deterministic. Step k is integrated inside the callback that receives the
  answer stamped t_k; answers with another stamp (stale, duplicate) are ignored. Nothing blocks:
  a supervisor timer re-publishes state k when an actuator appears or after ``step_timeout``
  without an answer, and warns (once per timeout) that the loop is stalled; the loop resumes as
  soon as any actuator answers.
* ``realtime`` -- a wall-clock timer advances one step per Ts (catching up in bursts if late);
  the force used is the answer for the step if it came in time, else the last force received
  (held), counted and warned about.

The run starts ``start_delay`` s after ``hopper/state`` has ``min_subscribers`` matched
subscriptions (and, in lockstep, ``muscle/force`` a publisher, and every node named in
``start_after_nodes`` subscribes to ``hopper/state`` or ``hopper/apex_event``), and ends by itself after
``max_hops`` apexes or ``max_sim_time`` seconds (0 = unlimited) or if the state stops being
finite.

For a runner that composes nodes in one process: ``node.done`` is an rclpy Future completed with
the reason string when the run ends. Spin with ``spin_until_future_complete(node.done,
timeout_sec=0.5)`` in a loop: the EventsExecutor of these wheels delivers nothing from
``spin()``, ``spin_once()`` or an unbounded ``spin_until_future_complete`` (measured). Keep
``start_delay``: nodes in one process still discover each other through DDS. ``node.finished``,
``node.stalled`` (lockstep: waiting longer than step_timeout), ``node.step`` (the k being
waited for), ``node.apex_count`` and ``node.apexes`` (list of (time, height)) are plain
attributes. ``main()`` exits 0 when the run ends.

Service ``hopper/reset`` (std_srvs/Trigger): drop the mass from the current ``release_height`` at
the next step boundary (y = release_height, v = 0, pattern clock restarted there).
"""

from __future__ import annotations

import math
import time

import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rcl_interfaces.msg import ParameterType, SetParametersResult
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from hop_ros.model.activation import RELEASE_RANGE
from hop_ros.model.errors import ModelInputError
from hop_ros.model.hopper import APEX, hold_step
from hop_ros.model.muscle import ground_force
from hop_ros.model.params import ARRAY_FIELDS, load_params
from hop_ros.interfaces import (APEX_EVENT, APEX_TOPIC, CLOCK_TOPIC, COMMAND_QOS, EVENT_QOS,
                                EVENT_TOPIC, FORCE_TOPIC, GROUND_FRAME, HOPPER_JOINT, MODES,
                                RELEASE_EVENT, RESET_SERVICE, STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.common import (StartupError, changed_values, declare_float, declare_int,
                                  declare_string, descriptor, profile, run_node, stamp_ns,
                                  time_msg)

_L0 = ARRAY_FIELDS.index('L0')  # in Params.as_array()
MAX_BURST = 50  # realtime: most steps taken in one timer callback when catching up


class SimulatorNode(Node):

    def __init__(self, **kwargs):
        super().__init__('simulator', **kwargs)
        lo, hi = RELEASE_RANGE
        self._release_height = declare_float(
            self, 'release_height', 1.05, lo, hi,
            'Height [m] the mass is dropped from (v = 0) at start and by hopper/reset.')
        period = declare_float(
            self, 'control_period', 0.001, 1e-5, 0.1,
            'Control period Ts [s]: the muscle force is sampled and held over each period. '
            'Must be a whole number of nanoseconds.', read_only=True)
        self._mode = declare_string(
            self, 'mode', 'lockstep',
            'lockstep: each step waits for the answer to that step (deterministic); realtime: '
            'wall-clock paced, the last force held if an answer is late.',
            choices=MODES, read_only=True)
        self._step_timeout = declare_float(
            self, 'step_timeout', 1.0, 0.01, 3600.0,
            'Lockstep: seconds without an answer before a stall warning and a re-publish.')
        self._max_hops = declare_int(
            self, 'max_hops', 0, 0, 1_000_000_000,
            'End the run after this many apexes (0 = unlimited).')
        self._max_sim_time = declare_float(
            self, 'max_sim_time', 0.0, 0.0, 1e7,
            'End the run at this simulation time [s] (0 = unlimited).')
        self._min_subscribers = declare_int(
            self, 'min_subscribers', 1, 0, 1000,
            'Start once hopper/state has this many matched subscriptions (e.g. 2 to wait for '
            'the actuator and the activation_pattern node).')
        # Subscriber counts cannot tell who listens (a recorder counts too); names can.
        self._start_after = [n for n in self.declare_parameter(
            'start_after_nodes', [''], descriptor(
                'Also wait until each of these nodes subscribes to hopper/state or '
                'hopper/apex_event (names from the ROS graph; empty = do not wait for names).',
                ptype=ParameterType.PARAMETER_STRING_ARRAY)).value if n]
        self._start_delay = declare_float(
            self, 'start_delay', 0.25, 0.0, 60.0,
            'Seconds to wait once the start condition holds, so that the other nodes\' own '
            'connections (activation_pattern -> actuator) are matched too.')
        params_file = declare_string(
            self, 'params_file', '',
            'Model parameter YAML (L0, m, g, ground_clamp are used here); empty = the '
            "package's config/params.yaml.", read_only=True)

        ts_ns = round(period * 1e9)
        if ts_ns <= 0 or abs(ts_ns - period * 1e9) > 1e-3:
            raise StartupError(f'control_period={period!r}: expected a whole number of '
                               f'nanoseconds in [1e-05, 0.1] s')
        try:
            params = load_params(params_file or None)
        except ModelInputError as exc:
            raise StartupError(str(exc)) from None
        self._p = params.as_array()
        # The descriptor's range cannot know L0 (params_file): a drop from below it starts in
        # stance, not from a release.
        error = self._release_error(self._release_height)
        if error:
            raise StartupError(error)
        self._ts_ns = ts_ns
        # Ts_ns / 1e9 is the double nearest to the period (0.001 for 1 ms), as the core uses.
        self._ts = ts_ns / 1e9
        self._ev = np.empty((4, 4))
        # Compile/load the kernels now, not on the first step of the loop.
        hold_step(1.1, 0.0, 0.0, self._ts, self._p, self._ev)

        # The run's state: step k is the one whose answer is awaited.
        self.step = 0
        self._y = self._release_height
        self._v = 0.0
        self._held_force = 0.0      # the force of the last step (ground force in the state)
        self.started = False
        self.finished = False
        self.stalled = False
        self.apex_count = 0
        self.apexes: list[tuple[float, float]] = []
        self.late_steps = 0          # realtime: steps that used a held force
        self.done = Future()
        self._pending_reset = False
        self._sent_wall = 0.0
        self._ready_since: float | None = None
        self._clock_listeners = 0
        self._wall0 = 0.0
        self._force_publishers = 0
        self._state_subscribers = 0
        self._answer: tuple[int, float] | None = None   # realtime: latest (stamp, force)

        self._clock_msg = Clock()
        self._state_msg = JointState(name=[HOPPER_JOINT], position=[0.0], velocity=[0.0],
                                     effort=[0.0])
        self._state_msg.header.frame_id = GROUND_FRAME
        self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, profile(STATE_QOS))
        self._state_pub = self.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self._apex_pub = self.create_publisher(Float64, APEX_TOPIC, profile(EVENT_QOS))
        self._event_pub = self.create_publisher(JointState, EVENT_TOPIC, profile(EVENT_QOS))
        self._force_sub = self.create_subscription(JointState, FORCE_TOPIC, self._on_force,
                                                   profile(COMMAND_QOS))
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._supervisor = self.create_timer(0.02, self._supervise)
        self._ticker = None
        if self._mode == 'realtime':
            self._ticker = self.create_timer(self._ts, self._on_tick)
        self.get_logger().info(
            f'{self._mode} hopper, Ts = {self._ts * 1e3:g} ms, release from '
            f'{self._release_height:g} m; waiting for {self._min_subscribers} subscriber(s) of '
            f'{STATE_TOPIC}' + (' and an actuator' if self._mode == 'lockstep' else ''))

    # -- parameters -------------------------------------------------------------------------

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        # Ranges and read-only flags are enforced by rclpy from the descriptors already.
        values = changed_values(params)
        error = self._release_error(values['release_height']) if 'release_height' in values \
            else None
        if error:
            return SetParametersResult(successful=False, reason=error)
        return SetParametersResult(successful=True)

    def _release_error(self, height: float) -> str | None:
        if height >= self._p[_L0]:
            return None
        return f'release_height={height!r}: expected >= L0 = {self._p[_L0]:g} m'

    def _apply_parameters(self, params: list[Parameter]) -> None:
        values = changed_values(params)
        self._release_height = values.get('release_height', self._release_height)
        self._step_timeout = values.get('step_timeout', self._step_timeout)
        self._max_hops = values.get('max_hops', self._max_hops)
        self._max_sim_time = values.get('max_sim_time', self._max_sim_time)
        self._min_subscribers = values.get('min_subscribers', self._min_subscribers)
        self._start_delay = values.get('start_delay', self._start_delay)

    # -- the loop ---------------------------------------------------------------------------

    def _supervise(self) -> None:
        if self.finished:
            return
        self._clock_listeners = self._clock_pub.get_subscription_count()
        subscribers = self._state_pub.get_subscription_count()
        publishers = self._force_sub.get_publisher_count()
        appeared = subscribers > self._state_subscribers or publishers > self._force_publishers
        self._state_subscribers, self._force_publishers = subscribers, publishers
        if not self.started:
            ready = subscribers >= self._min_subscribers and (
                self._mode == 'realtime' or publishers >= 1) and self._named_listeners_present()
            if not ready:
                self._ready_since = None
            elif self._ready_since is None:
                self._ready_since = time.monotonic()
            elif time.monotonic() - self._ready_since >= self._start_delay:
                self._start()
            return
        if self._mode != 'lockstep':
            return
        waited = time.monotonic() - self._sent_wall
        if appeared:
            # A new actuator missed state k (volatile QoS): give it the step to answer.
            self._publish_state()
        elif waited > self._step_timeout:
            self.stalled = True
            self.get_logger().warning(
                f'lockstep stalled: no {FORCE_TOPIC} answer for step {self.step} '
                f'(t = {self.step * self._ts:.6f} s) after {waited:.1f} s; '
                f'{publishers} publisher(s) of {FORCE_TOPIC}; waiting and re-sending the state')
            self._publish_state()

    def _named_listeners_present(self) -> bool:
        if not self._start_after:
            return True
        names = {info.node_name
                 for topic in (STATE_TOPIC, EVENT_TOPIC)
                 for info in self.get_subscriptions_info_by_topic(self.resolve_topic_name(topic))}
        return all(name in names for name in self._start_after)

    def _start(self) -> None:
        self.started = True
        self._wall0 = time.monotonic()
        self._release(self._release_height)
        self._publish_state()

    def _on_force(self, msg: JointState) -> None:
        if not self.started or self.finished:
            return
        if not msg.effort or not math.isfinite(msg.effort[0]):
            self.get_logger().warning(
                f'{FORCE_TOPIC}: effort={list(msg.effort)!r}: expected one finite force [N]; '
                f'ignored', throttle_duration_sec=1.0)
            return
        ns = stamp_ns(msg.header.stamp)
        if self._mode == 'realtime':
            self._answer = (ns, float(msg.effort[0]))
            return
        if ns != self.step * self._ts_ns:
            return  # an answer to an earlier step (duplicate or stale): already integrated
        if self.stalled:
            self.stalled = False
            self.get_logger().info(f'lockstep resumed at step {self.step}')
        self._advance(float(msg.effort[0]))
        if not self.finished:
            self._publish_state()

    def _on_tick(self) -> None:
        if not self.started or self.finished:
            return
        due = int((time.monotonic() - self._wall0) / self._ts)
        for _ in range(min(due - self.step, MAX_BURST)):
            answer = self._answer
            if answer is not None and answer[0] == self.step * self._ts_ns:
                force = answer[1]
            else:
                # Late or missing answer: hold the last force received.
                force = answer[1] if answer is not None else 0.0
                self.late_steps += 1
                self.get_logger().warning(
                    f'realtime: no answer for step {self.step} in time; holding the last force '
                    f'({self.late_steps} late steps so far)', throttle_duration_sec=2.0)
            self._advance(force)
            if self.finished:
                return
            self._publish_state()

    def _advance(self, force: float) -> None:
        """Integrate step k with ``force`` held; publish its events; move to boundary k+1."""
        t_k = self.step * self._ts
        y, v, n = hold_step(self._y, self._v, force, self._ts, self._p, self._ev)
        self._y, self._v, self._held_force = float(y), float(v), force
        for i in range(n):
            if self._ev[i, 0] == APEX:
                self._on_apex(t_k + float(self._ev[i, 1]), float(self._ev[i, 2]))
        self.step += 1
        if not (math.isfinite(self._y) and self._y >= 0.0):
            self.get_logger().error(
                f'state left the model at t = {self.step * self._ts:.6f} s '
                f'(y = {self._y!r} m): ending the run')
            self._finish('non-finite state')
            return
        if self._max_hops and self.apex_count >= self._max_hops:
            self._finish(f'{self.apex_count} apexes')
        elif self._max_sim_time and self.step * self._ts >= self._max_sim_time:
            self._finish(f'sim time {self.step * self._ts:g} s')
        elif self._pending_reset:
            self._pending_reset = False
            self._release(self._release_height)

    def _on_apex(self, t_apex: float, height: float) -> None:
        self.apex_count += 1
        self.apexes.append((t_apex, height))
        self._event_pub.publish(self._event_msg(APEX_EVENT, height, round(t_apex * 1e9)))
        self._apex_pub.publish(Float64(data=height))

    def _release(self, height: float) -> None:
        self._y, self._v, self._held_force = float(height), 0.0, 0.0
        self._event_pub.publish(self._event_msg(RELEASE_EVENT, height,
                                                self.step * self._ts_ns))

    def _event_msg(self, kind: str, height: float, ns: int) -> JointState:
        msg = JointState(name=[kind], position=[height])
        msg.header.stamp = time_msg(ns)
        msg.header.frame_id = GROUND_FRAME
        return msg

    def _publish_state(self) -> None:
        # The messages are reused (publish serialises at once): building fresh ones costs more
        # than the rest of a step.
        sec, nanosec = divmod(self.step * self._ts_ns, 1_000_000_000)
        msg = self._state_msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        on_ground = self._y < self._p[_L0] or (self._y == self._p[_L0] and self._v <= 0.0)
        msg.position[0] = self._y
        msg.velocity[0] = self._v
        msg.effort[0] = float(ground_force(self._held_force, self._p)) if on_ground else 0.0
        self._state_pub.publish(msg)
        self._sent_wall = time.monotonic()
        # After the state, so it is off the critical path; skipped while nobody listens (the
        # supervisor refreshes the count at 50 Hz).
        if self._clock_listeners:
            stamp = self._clock_msg.clock
            stamp.sec, stamp.nanosec = sec, nanosec
            self._clock_pub.publish(self._clock_msg)

    def _finish(self, reason: str) -> None:
        self.finished = True
        self.stalled = False
        wall = time.monotonic() - self._wall0
        self.get_logger().info(f'run finished: {reason} at t = {self.step * self._ts:.6f} s '
                               f'(step {self.step}; {wall:.2f} s wall, '
                               f'{self.step / max(wall, 1e-9):.0f} steps/s)')
        if not self.done.done():
            self.done.set_result(reason)

    # -- reset ------------------------------------------------------------------------------

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        height = self._release_height
        if self.finished:
            response.success = False
            response.message = (f'run finished at t = {self.step * self._ts:.6f} s; '
                                f'no drop (restart the simulator)')
            return response
        if not self.started:
            response.success = True
            response.message = f'drop from {height:g} m at sim time 0.000000 s (the start)'
            return response
        self._pending_reset = True
        # Lockstep applies it after the awaited step k, i.e. at boundary k+1; realtime likewise.
        boundary = self.step + 1
        response.success = True
        response.message = (f'drop from {height:g} m at sim time {boundary * self._ts:.6f} s '
                            f'(step {boundary})')
        return response


def main(args=None):
    import sys
    sys.exit(run_node(SimulatorNode, args, name='simulator'))


if __name__ == '__main__':
    main()
