"""simulator: the hopper's mechanics, one control period at a time, fed by an actuator's force.

Step k covers [k·Ts, (k+1)·Ts); the force answering ``hopper/state`` k is held over it and
integrated in closed form by :func:`hop_ros.model.hopper.hold_step`, the step of the core's
sampled-control mode, so the live loop and the offline model are the same physics. The control
period is the only time step. ``lockstep`` waits for each step's answer (deterministic);
``realtime`` paces steps by the wall clock and holds the last force when an answer is late.

Start: the simulator first looks for another run in its domain and namespace (an older one's
durable ``hopper/run_info`` refuses this one, exit 2), then publishes the release and the state
of step 0 (a probe), and steps only once every node in ``wait_for_nodes`` subscribes to
``hopper/state`` and an answer to that probe has arrived. Events are durable, so nodes that join
later still get the whole run.
Topics, timing and the reset service: msg_docs/ (README.md has the step diagram).
"""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rcl_interfaces.msg import SetParametersResult
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from hop_ros.interfaces import (APEX_EVENT, APEX_TOPIC, CLOCK_TOPIC, COMMAND_QOS, DIAGNOSTICS_QOS,
                                DIAGNOSTICS_TOPIC, DISCOVERY_WINDOW, EVENT_QOS, EVENT_TOPIC,
                                GROUND_FRAME, HOPPER_JOINT, RELEASE_EVENT, RESET_SERVICE,
                                RUN_INFO_QOS, RUN_INFO_READER_QOS, RUN_INFO_TOPIC, STATE_QOS,
                                STATE_TOPIC)
from hop_ros.model.activation import RELEASE_RANGE
from hop_ros.model.hopper import APEX, hold_step, on_ground
from hop_ros.model.muscle import ground_force
from hop_ros.model.perturbation import PerturbationSchedule
from hop_ros.nodes import run_info
from hop_ros.nodes.command import command_type, read_command
from hop_ros.nodes.common import changed_values, profile, run_node, time_msg
from hop_ros.nodes.diagnostics import loop_diagnostics
from hop_ros.nodes.loop_stats import LoopStats
from hop_ros.nodes.simulator_params import declare_simulator

# Realtime: a few steps late are caught up at once (each with the force it has); further
# behind (the process was descheduled), the schedule slips instead: integrating a burst of
# steps with held forces would be wrong physics, and the answers could never catch up.
MAX_CATCH_UP = 5
DIAGNOSTICS_PERIOD = 1.0  # [s] wall time
LATE_LOG_PERIOD = 2.0     # [s] at most one late-step warning this often
WAITING, PROBING, RUNNING, FINISHED = 'waiting', 'probing', 'running', 'finished'


class SimulatorNode(Node):

    def __init__(self, **kwargs):
        super().__init__('simulator', **kwargs)
        self._cfg = cfg = declare_simulator(self)
        self._ts_ns, self._ts, self._mode = cfg.ts_ns, cfg.ts, cfg.mode
        self._p, self._L0 = cfg.params.as_array(), cfg.params.L0
        lo, hi = RELEASE_RANGE
        self._schedule = PerturbationSchedule(cfg.perturb_every, cfg.perturb_size,
                                              max(lo, self._L0 + 1e-6), hi)
        self._ev = np.empty((4, 4))
        hold_step(1.1, 0.0, 0.0, self._ts, self._p, self._ev)   # compile/load now, not in step 0

        # The run: step k is the one whose answer is awaited; the state is at its start.
        self.phase = WAITING
        self.step = 0
        self._y, self._v, self._held_force = self._cfg.release_height, 0.0, 0.0
        self._pending_release: float | None = None
        self.apex_count = 0
        self.apexes: list[tuple[float, float]] = []
        self.stats = LoopStats()
        self.done = Future()
        self.exit_status = 0
        self.stalled = False
        self._answer: tuple[tuple[int, int] | None, float] | None = None   # realtime: latest
        self._sent = [(-1, 0.0), (-1, 0.0)]      # (step, wall time) of the last two states
        self._probe_since = 0.0
        self._late_logged = -LATE_LOG_PERIOD
        self._waited_step = -1                    # realtime: the step that waited for its answer
        self._wall0 = 0.0       # realtime: the schedule's origin (moved back by slips)
        self._started = 0.0     # when stepping began
        self._counts = (0, 0)                    # state subscribers, command publishers
        self._clock_on = False   # /clock is published from its first listener on
        self._up_since = time.monotonic()
        self._heard: set[str] = set()            # the runs whose run_info came (ours too)

        self._info = run_info.new_run(
            self.get_fully_qualified_name(), mode=self._mode, control_period=self._ts,
            release_height=self._cfg.release_height, perturb_every=self._schedule.every,
            perturb_size=self._schedule.size, params=self._cfg.params.to_dict())
        self._clock_msg = Clock()
        self._state_msg = JointState(name=[HOPPER_JOINT], position=[0.0], velocity=[0.0],
                                     effort=[0.0])
        self._state_msg.header.frame_id = GROUND_FRAME
        self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, profile(STATE_QOS))
        self._state_pub = self.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self._apex_pub = self.create_publisher(Float64, APEX_TOPIC, profile(EVENT_QOS))
        self._event_pub = self.create_publisher(JointState, EVENT_TOPIC, profile(EVENT_QOS))
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               profile(DIAGNOSTICS_QOS))
        self._info_pub = self.create_publisher(String, RUN_INFO_TOPIC, profile(RUN_INFO_QOS))
        self._command_sub = self.create_subscription(
            command_type(self._cfg.command_form), self._cfg.command_topic, self._on_command,
            profile(COMMAND_QOS))
        self._info_sub = self.create_subscription(String, RUN_INFO_TOPIC, self._on_run_info,
                                                  profile(RUN_INFO_READER_QOS))
        self.create_service(Trigger, RESET_SERVICE, self._on_reset)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._info_pub.publish(run_info.to_msg(self._info))
        self.create_timer(0.02, self._supervise)
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        if self._mode == 'realtime':
            self.create_timer(self._ts, self._on_tick)
        waits = ', '.join(self._cfg.wait_for) or 'no node by name'
        self.get_logger().info(
            f'{self._mode} hopper, Ts = {self._ts * 1e3:g} ms, release from '
            f'{self._cfg.release_height:g} m; waiting for {waits} and an answer on '
            f'{self._command_sub.topic_name} (run {self._info["run_id"][:8]})')

    # -- parameters -------------------------------------------------------------------------

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        # Ranges and read-only flags are enforced by rclpy from the descriptors already.
        values = changed_values(params)
        error = self._cfg.release_error(values['release_height']) \
            if 'release_height' in values else None
        return SetParametersResult(successful=error is None, reason=error or '')

    def _apply_parameters(self, params: list[Parameter]) -> None:
        self._cfg.update(changed_values(params))
        self._schedule.every, self._schedule.size = (self._cfg.perturb_every,
                                                     self._cfg.perturb_size)

    # -- start and supervision --------------------------------------------------------------

    def _supervise(self) -> None:
        if self.phase == FINISHED:
            return
        # Once on, it stays on: a recorder beside a run lost 118 consecutive /clock samples
        # (while every state came) when this count read 0 for a moment, mid-run, on a busy
        # machine; a publish nobody reads costs little.
        self._clock_on = self._clock_on or self._clock_pub.get_subscription_count() > 0
        counts = (self._state_pub.get_subscription_count(),
                  self._command_sub.get_publisher_count())
        appeared = counts[0] > self._counts[0] or counts[1] > self._counts[1]
        self._counts = counts
        now = time.monotonic()
        if self.phase == WAITING:
            if self._no_older_run_in_sight(now) and self._named_listeners_present():
                self.phase, self._probe_since = PROBING, now
                self._release(self._cfg.release_height)
                self._publish_state()
            return
        if self.phase == PROBING and self._cfg.start_timeout and \
                now - self._probe_since > self._cfg.start_timeout:
            self.get_logger().error(
                f'no answer on {self._command_sub.topic_name} to the probe state within '
                f'{self._cfg.start_timeout:g} s ({counts[1]} publisher(s)): is an actuator '
                f'running in this domain and namespace? Not started (nothing was simulated)')
            self._finish('no actuator answered the probe', status=1)
            return
        if self.phase == RUNNING and self._mode == 'realtime':
            return
        waited = now - self._sent[-1][1]
        if appeared:
            # A new listener missed the state (volatile QoS): give it the step to answer.
            self._publish_state()
        elif waited > self._cfg.step_timeout:
            self.stalled = True
            what = 'start: waiting for an answer to the probe state' if self.phase == PROBING \
                else f'lockstep stalled: no answer for step {self.step}'
            self.get_logger().warning(
                f'{what} (t = {self.step * self._ts:.6f} s) after {waited:.1f} s on '
                f'{self._command_sub.topic_name} ({counts[1]} publisher(s)); re-sending the '
                f'state')
            self._publish_state()

    def _named_listeners_present(self) -> bool:
        if not self._cfg.wait_for:
            return True
        names = {info.node_name for pub in (self._state_pub, self._event_pub)
                 for info in self.get_subscriptions_info_by_topic(pub.topic_name)}
        return all(name in names for name in self._cfg.wait_for)

    def _no_older_run_in_sight(self, now: float) -> bool:
        """Whether this run may begin: an older run in the domain would have been heard by now.

        Its release would otherwise land in the other run's analysis before the refusal. Past
        the discovery window, every run_info writer the graph shows must have matched our reader
        and its durable sample come; five windows bound the wait (a writer that never publishes).
        """
        waited = now - self._up_since
        if waited < DISCOVERY_WINDOW:
            return False
        writers = self.count_publishers(RUN_INFO_TOPIC)
        return waited >= 5 * DISCOVERY_WINDOW or (
            self._info_sub.get_publisher_count() >= writers and len(self._heard) >= writers)

    def _on_run_info(self, msg: String) -> None:
        other = run_info.parse(msg)
        self._heard.add(msg.data if other is None else other['run_id'])
        if other is None or other['run_id'] == self._info['run_id'] \
                or not run_info.is_older(other, self._info) or self.phase == FINISHED:
            return
        line = run_info.conflict_line(str(self.context.get_domain_id()), self.get_namespace(),
                                      other)
        self.get_logger().error(line)
        self._finish('another simulator in this domain and namespace', status=2)

    # -- the loop ---------------------------------------------------------------------------

    def _on_command(self, msg) -> None:
        if self.phase not in (PROBING, RUNNING):
            return
        stamp, force = read_command(msg, self._cfg.command_form)
        if force is None:
            self.get_logger().warning(
                f'{self._command_sub.topic_name}: {msg!r:.120}: expected one finite force [N]; '
                f'ignored', throttle_duration_sec=1.0)
            return
        step = self.step if stamp is None else self._step_of(stamp)
        now = time.monotonic()
        for sent_step, wall in self._sent:
            if sent_step == step:
                self.stats.reply(now - wall)
        if self.phase == PROBING and step == 0:
            self._start_running(now)
        if self._mode == 'realtime':
            self._answer = (step, force)
            if step == self.step and self.phase == RUNNING and \
                    now > self._wall0 + (step + 1) * self._ts:
                self._on_tick()   # a late answer the loop is waiting for: its step is due
            return
        if step != self.step:
            return  # an answer to an earlier step (duplicate or stale): already integrated
        if self.stalled:
            self.stalled = False
            self.get_logger().info(f'lockstep resumed at step {self.step}')
        self.stats.step(False)
        self._advance(force)
        if self.phase != FINISHED:
            self._publish_state()

    def _start_running(self, now: float) -> None:
        self.phase, self._wall0, self._started, self.stalled = RUNNING, now, now, False
        self.get_logger().info(f'{self._mode} started: the probe state was answered on '
                               f'{self._command_sub.topic_name}')

    def _step_of(self, stamp: tuple[int, int]) -> int:
        ns = stamp[0] * 1_000_000_000 + stamp[1]
        return ns // self._ts_ns if ns % self._ts_ns == 0 else -1

    def _on_tick(self) -> None:
        if self.phase != RUNNING:
            return
        now = time.monotonic()
        due = int((now - self._wall0) / self._ts)
        if due - self.step > MAX_CATCH_UP:
            slip = (due - self.step - 1) * self._ts
            self._wall0 += slip
            self.stats.slip(slip)
            due = self.step + 1
        for _ in range(due - self.step):
            answer = self._answer
            answered = answer is not None and answer[0] == self.step
            lateness = now - (self._wall0 + (self.step + 1) * self._ts)
            if not answered and lateness < self._cfg.max_wait:
                # The answer may still come: its arrival integrates the step (the schedule
                # slips by the wait).
                self._waited_step = self.step
                return
            # In time, or late but here; else (missing past max_wait) the last force is held.
            force = answer[1] if answer is not None else 0.0
            late = not answered or self._waited_step == self.step
            self.stats.step(late, lateness, held=not answered)
            if not answered and now - self._late_logged >= LATE_LOG_PERIOD:
                # Throttled here: rclpy's own throttle costs ~0.2 ms a call, on every late step.
                self._late_logged = now
                self.get_logger().warning(
                    f'realtime: no answer for step {self.step} within '
                    f'{self._cfg.max_wait * 1e3:g} ms of its deadline; holding the last force '
                    f'({self.stats.held_steps} held so far)')
            self._advance(force)
            if self.phase == FINISHED:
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
            self._finish('state left the model', status=1)
        elif self._cfg.max_hops and self.apex_count >= self._cfg.max_hops:
            self._finish(f'{self.apex_count} apexes')
        elif self._cfg.max_sim_time and self.step * self._ts >= self._cfg.max_sim_time:
            self._finish(f'sim time {self.step * self._ts:g} s')
        elif self._pending_release is not None:
            height, self._pending_release = self._pending_release, None
            self._release(height)

    def _on_apex(self, t_apex: float, height: float) -> None:
        self.apex_count += 1
        self.apexes.append((t_apex, height))
        ns = round(t_apex * 1e9)
        self._event_pub.publish(self._event_msg(APEX_EVENT, height, ns))
        self._apex_pub.publish(Float64(data=height))
        target = self._schedule.on_event(APEX_EVENT, height, ns)
        if target is not None and self._pending_release is None:
            self._pending_release = target

    def _release(self, height: float) -> None:
        self._y, self._v, self._held_force = float(height), 0.0, 0.0
        ns = self.step * self._ts_ns
        self._event_pub.publish(self._event_msg(RELEASE_EVENT, height, ns))
        self._schedule.on_event(RELEASE_EVENT, height, ns)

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
        msg.position[0] = self._y
        msg.velocity[0] = self._v
        msg.effort[0] = float(ground_force(self._held_force, self._p)) \
            if on_ground(self._y, self._v, self._L0) else 0.0
        self._state_pub.publish(msg)
        self._sent = [self._sent[-1], (self.step, time.monotonic())]
        # After the state, so it is off the critical path; skipped until somebody listens (the
        # supervisor looks at 50 Hz).
        if self._clock_on:
            stamp = self._clock_msg.clock
            stamp.sec, stamp.nanosec = sec, nanosec
            self._clock_pub.publish(self._clock_msg)

    def report(self) -> dict:
        """The loop's accounting (msg_docs/diagnostics.md), also published on /diagnostics."""
        wall = time.monotonic() - self._started if self._started else 0.0
        return dict(self.stats.report(), mode=self._mode, phase=self.phase,
                    sim_time=self.step * self._ts, apexes=self.apex_count,
                    run_id=self._info['run_id'],
                    real_time_factor=self.step * self._ts / wall if wall > 0 else None)

    def _publish_diagnostics(self) -> None:
        if self.phase != WAITING:
            self._diag_pub.publish(loop_diagnostics(
                self.report(), self.get_name(), self.get_fully_qualified_name(),
                self.get_clock().now().to_msg()))

    def _finish(self, reason: str, status: int = 0) -> None:
        if self.phase == FINISHED:
            return
        self.phase = FINISHED
        self.stalled = False
        self.exit_status = status
        if self._started:
            self._publish_diagnostics()
        # The outcome goes into the durable run description: a late joiner still learns it.
        self._info['result'] = dict(self.report(), reason=reason, exit_status=status)
        self._info_pub.publish(run_info.to_msg(self._info))
        wall = time.monotonic() - self._started if self._started else 0.0
        self.get_logger().info(f'run finished: {reason} at t = {self.step * self._ts:.6f} s '
                               f'(step {self.step}; {wall:.2f} s wall, '
                               f'{self.step / max(wall, 1e-9):.0f} steps/s; '
                               f'{self.stats.late_steps} late, {self.stats.held_steps} held)')
        if not self.done.done():
            self.done.set_result(reason)

    # -- reset ------------------------------------------------------------------------------

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        height = self._cfg.release_height
        if self.phase == FINISHED:
            response.success = False
            response.message = (f'run finished at t = {self.step * self._ts:.6f} s; '
                                f'no drop (restart the simulator)')
            return response
        if self.phase == WAITING:
            response.success = True
            response.message = f'drop from {height:g} m at sim time 0.000000 s (the start)'
            return response
        self._pending_release = height
        # Applied after the awaited step k, at boundary k+1 (both modes).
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
