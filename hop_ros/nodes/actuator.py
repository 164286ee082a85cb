"""actuator: answers every measured state with the muscle force of the chosen law.

For each state (sensor_msgs/JointState on ``state_topic``, the joint ``joint_name``: position =
the mass height y or the leg length, velocity = its rate) it publishes the force
F = :meth:`hop_ros.model.muscle.MuscleLaw.force` (a, y, ydot), L = min(y, L0), in the
``command_form`` it is asked for (our stamped JointState on ``muscle/force``, or ros2_control's
Float64MultiArray on ``<controller>/commands``). The force is the muscle's, not clamped: the
ground (the simulator, or the real contact) decides what it transmits. Nothing here knows the
simulator: any source of state works.

The activation ``a`` (``activation_source``): the value stamped for the state's own step on
``muscle/activation_stamped`` (published a step ahead by activation_pattern), waiting at most
``activation_timeout`` for it (``stamped``; ``auto``: only while that topic has a publisher), or
the latest valid ``muscle/activation`` (``latest``); a state whose value does not come in time is
answered with the previous answer's activation. ``activation_timeout`` 0 never waits: what a
realtime loop needs, once the first stamped value has come (for it, every actuator waits up to
FIRST_VALUE_WAIT: a run must not start on activations its pattern node has not yet computed).
See msg_docs/muscle_activation_stamped.md.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict

from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from hop_ros.interfaces import (ACTIVATION_SOURCES, ACTIVATION_STAMPED_QOS,
                                ACTIVATION_STAMPED_TOPIC, ACTIVATION_TOPIC, COMMAND_FORMS,
                                COMMAND_QOS, HOPPER_JOINT, MAX_LEAD_STEPS, STATE_QOS,
                                STATE_TOPIC)
from hop_ros.model.errors import ModelInputError
from hop_ros.model.muscle import LAWS, MuscleLaw
from hop_ros.nodes.command import command_topic, command_type, fill_command, new_command
from hop_ros.nodes.common import (StartupError, changed_values, choice_error, declare_float,
                                  declare_string, profile, stamp_ns)
from hop_ros.nodes.model_params import declare_model_params, model_params

# Stamped activations remembered: a whole lead ahead, and a few steps behind.
STAMPED_KEEP = MAX_LEAD_STEPS + 64
# The longest wait for the first stamped value [s], or activation_timeout if longer: a pattern
# node whose publisher is up may still be starting (0.5 s beside a busy core).
FIRST_VALUE_WAIT = 5.0


class ActuatorNode(Node):

    def __init__(self, **kwargs):
        super().__init__('actuator', **kwargs)
        # First: destroy_node() reads them, also after a constructor that raised.
        self.answers = 0
        self.fallbacks = 0   # answers given with the previous activation, not their step's own
        # Where a loop starved: the longest run of fallbacks in a row, as (answers, stamp [ns] of
        # its first state, stamp [ns] of the newest value then: behind it, the pattern node was
        # behind).
        self.longest_run = (0, 0, 0)
        self._run = (0, 0, 0)
        declare_string(self, 'fl_model', 'hill', 'Force-length law Fl.', choices=LAWS)
        declare_string(self, 'fv_model', 'hill', 'Force-velocity law Fv.', choices=LAWS)
        self._base = declare_model_params(self, read_only=False)
        self._source = declare_string(
            self, 'activation_source', 'auto',
            f'stamped: answer the state stamped t with the activation stamped t from '
            f'{ACTIVATION_STAMPED_TOPIC} (waiting for it); auto: the same while that topic has '
            f'a publisher; latest: the latest {ACTIVATION_TOPIC}.', choices=ACTIVATION_SOURCES)
        self._timeout = declare_float(
            self, 'activation_timeout', 2.0, 0.0, 60.0,
            'Longest wait [s] for the stamped activation of a state before the previous '
            "answer's activation is used instead (0 = never wait: a realtime loop). Generous "
            'by default: on a loaded machine a process can be descheduled for tens of ms, and '
            'a fallback changes the physics of that step in lockstep.')
        self._activation = declare_float(
            self, 'initial_activation', 0.0, 0.0, 1.0,
            'Activation used until the first valid activation message.', read_only=True)
        state_topic = declare_string(
            self, 'state_topic', STATE_TOPIC,
            "Where the measured state comes from: hopper/state (the simulator's), or "
            "/joint_states (ros2_control's joint_state_broadcaster).", read_only=True)
        self._joint = declare_string(
            self, 'joint_name', HOPPER_JOINT,
            'The joint of the state messages whose position/velocity drive the muscle.')
        self._form = declare_string(
            self, 'command_form', COMMAND_FORMS[0],
            "joint_state (stamped, on muscle/force) or float64_multi_array (ros2_control's "
            'forward command controller with interface_name effort).', choices=COMMAND_FORMS,
            read_only=True)
        topic = command_topic(self._form, declare_string(
            self, 'command_topic', '',
            "Topic of the force commands ('' = muscle/force, or effort_controller/commands "
            'for float64_multi_array).', read_only=True))
        try:
            self._law = self._build_law({})
        except ModelInputError as exc:
            raise StartupError(str(exc)) from None
        self._law.force(0.5, 0.95, -1.0)   # compile/load the kernel now, not on the first state

        self._stamped: OrderedDict[int, float] = OrderedDict()
        self._pending: JointState | None = None   # a state waiting for its activation
        self._pending_deadline = 0.0
        self._pending_wait = 0.0

        self._command = new_command(self._form)
        self._command_pub = self.create_publisher(command_type(self._form), topic,
                                                  profile(COMMAND_QOS))
        # Created first: when a state and its activation are both waiting, rclpy's executor
        # takes them in this order (with the state first, a busy actuator draining a burst of
        # values ahead took each value just after its state, which then lacked it).
        self._stamped_sub = self.create_subscription(
            JointState, ACTIVATION_STAMPED_TOPIC, self._on_stamped_activation,
            profile(ACTIVATION_STAMPED_QOS))
        self.create_subscription(Float64, ACTIVATION_TOPIC, self._on_activation,
                                 profile(COMMAND_QOS))
        self.create_subscription(JointState, state_topic, self._on_state, profile(STATE_QOS))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(0.005, self._check_pending)
        self.get_logger().info(f'{self._law.name} actuator ready: {state_topic} -> '
                               f'{self._command_pub.topic_name} ({self._form})')

    # -- parameters -------------------------------------------------------------------------

    def _build_law(self, changes: dict) -> MuscleLaw:
        """The law for the current parameters with ``changes`` applied (ModelInputError)."""
        laws = {}
        for name in ('fl_model', 'fv_model'):
            laws[name] = changes[name] if name in changes else self.get_parameter(name).value
            error = choice_error(name, laws[name], LAWS)
            if error:
                raise ModelInputError(error)
        return MuscleLaw(laws['fl_model'], laws['fv_model'],
                         model_params(self, changes, self._base))

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        values = changed_values(params)
        error = choice_error('activation_source', values['activation_source'],
                             ACTIVATION_SOURCES) if 'activation_source' in values else None
        if error:
            return SetParametersResult(successful=False, reason=error)
        try:
            self._build_law(values)
        except ModelInputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        values = changed_values(params)
        self._source = values.get('activation_source', self._source)
        self._timeout = values.get('activation_timeout', self._timeout)
        self._joint = values.get('joint_name', self._joint)
        law = self._build_law({})
        if law.name != self._law.name or law.params != self._law.params:
            self._law = law
            self.get_logger().info(f'now {law.name} ({", ".join(sorted(values))} changed)')

    # -- activation -------------------------------------------------------------------------

    def _valid_activation(self, a: float, source: str) -> float | None:
        if not math.isfinite(a):
            self.get_logger().error(
                f'{source}: activation={a!r}: expected a finite number in [0, 1]; rejected, '
                f'keeping {self._activation:g}', throttle_duration_sec=1.0)
            return None
        if not 0.0 <= a <= 1.0:
            clamped = min(max(a, 0.0), 1.0)
            self.get_logger().warning(
                f'{source}: activation={a!r} outside [0, 1]; clamped to {clamped:g}',
                throttle_duration_sec=1.0)
            return clamped
        return a

    def _on_activation(self, msg: Float64) -> None:
        a = self._valid_activation(float(msg.data), ACTIVATION_TOPIC)
        if a is not None:
            self._activation = a

    def _on_stamped_activation(self, msg: JointState) -> None:
        if not msg.position:
            self.get_logger().error(f'{ACTIVATION_STAMPED_TOPIC}: empty position; expected '
                                    f'[activation]', throttle_duration_sec=1.0)
            return
        a = self._valid_activation(float(msg.position[0]), ACTIVATION_STAMPED_TOPIC)
        if a is None:
            return
        ns = stamp_ns(msg.header.stamp)
        self._stamped[ns] = a
        self._stamped.move_to_end(ns)
        while len(self._stamped) > STAMPED_KEEP:
            self._stamped.popitem(last=False)
        pending = self._pending
        if pending is not None and stamp_ns(pending.header.stamp) == ns:
            self._pending = None
            self._answer(pending, a)

    # -- state -> force ---------------------------------------------------------------------

    def _joint_index(self, msg: JointState) -> int | None:
        """Index of the driving joint in ``msg`` (a lone unnamed joint counts), or None."""
        if self._joint in msg.name:
            i = msg.name.index(self._joint)
        elif not msg.name:
            i = 0
        else:
            return None
        if len(msg.position) <= i or len(msg.velocity) <= i \
                or not (math.isfinite(msg.position[i]) and math.isfinite(msg.velocity[i])):
            return None
        return i

    def _on_state(self, msg: JointState) -> None:
        if self._joint_index(msg) is None:
            self.get_logger().error(
                f'state: name={list(msg.name)!r} position={list(msg.position)!r} velocity='
                f'{list(msg.velocity)!r}: expected joint {self._joint!r} with a finite position '
                f'and velocity; not answered', throttle_duration_sec=1.0)
            return
        if self._source != 'latest':
            a = self._stamped.get(stamp_ns(msg.header.stamp))
            if a is not None:
                self._answer(msg, a)
                return
            if self._source == 'stamped' or self._stamped_sub.get_publisher_count() > 0:
                if self._timeout == 0.0 and self._stamped:
                    # A realtime answer without its step's own activation.
                    self._answer(msg, self._activation, own=False)
                    return
                else:
                    pending = self._pending
                    if pending is not None:
                        if pending.header.stamp == msg.header.stamp:
                            return   # the same state re-sent: still waiting for its activation
                        self._answer_late()
                    self._pending = msg
                    self._pending_wait = self._timeout if self._stamped else \
                        max(self._timeout, FIRST_VALUE_WAIT)
                    self._pending_deadline = time.monotonic() + self._pending_wait
                    return
        self._answer(msg, self._activation)

    def _check_pending(self) -> None:
        if self._pending is not None and time.monotonic() >= self._pending_deadline:
            self._answer_late()

    def _answer_late(self) -> None:
        msg, self._pending = self._pending, None
        self.get_logger().warning(
            f'no {ACTIVATION_STAMPED_TOPIC} for the state at t = '
            f'{stamp_ns(msg.header.stamp) / 1e9:.6f} s within {self._pending_wait:g} s; using the '
            f'previous activation {self._activation:g}', throttle_duration_sec=2.0)
        self._answer(msg, self._activation, own=False)

    def _answer(self, state: JointState, a: float, own: bool = True) -> None:
        """Publish the force for ``state`` at activation ``a``; ``own``: its step's own value."""
        if own:
            self._run = (0, 0, 0)
        else:
            self.fallbacks += 1
            n, first, newest = self._run
            if n == 0:
                first, newest = stamp_ns(state.header.stamp), max(self._stamped, default=0)
            self._run = (n + 1, first, newest)
            if n + 1 > self.longest_run[0]:
                self.longest_run = self._run
        i = self._joint_index(state)
        force = self._law.force(a, state.position[i], state.velocity[i])
        # What a state without its own value gets: the activation of the step before (the
        # latest stamped value may be one for a step ahead).
        self._activation = a
        fill_command(self._command, self._form, force, a, state.header.stamp,
                     state.header.frame_id)
        self._command_pub.publish(self._command)
        self.answers += 1

    def destroy_node(self) -> None:
        if self.fallbacks:
            n, first, newest = self.longest_run
            self.get_logger().info(
                f'{self.fallbacks} of {self.answers} answers used the previous activation: '
                f"their step's own {ACTIVATION_STAMPED_TOPIC} had not arrived. The longest run, "
                f'{n} in a row, began at the state of t = {first / 1e9:.3f} s, when the newest '
                f'value was for t = {newest / 1e9:.3f} s')
        super().destroy_node()


def main(args=None):
    import sys

    from hop_ros.nodes.common import run_node
    sys.exit(run_node(ActuatorNode, args, name='actuator'))


if __name__ == '__main__':
    main()
