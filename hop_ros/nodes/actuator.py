"""actuator: answers every measured state with the muscle force of the chosen law.

For each ``hopper/state`` (sensor_msgs/JointState: position y [m], velocity ydot [m/s]) it
publishes ``muscle/force`` (JointState, header.stamp = the state's stamp, name ['muscle'],
effort [F], position [activation used]) with F = :meth:`hop_ros.model.muscle.MuscleLaw.force`
(a, y, ydot): L = min(y, L0), v = ydot as measured. The force is the muscle's (not clamped: the
ground, i.e. the simulator or the real contact, decides what it transmits). Any source of state
works -- our simulator, a bag, a real leg: nothing here knows about the simulator.

Activation ``a``:

* ``muscle/activation`` (std_msgs/Float64): the latest valid value is used. NaN/inf is rejected
  (throttled error, last valid value kept); values outside [0, 1] are clamped (throttled
  warning). Before any message, ``initial_activation`` is used.
* ``muscle/activation_stamped`` (JointState, header.stamp = the simulation time of the step the
  value is meant for, position [a]): published by activation_pattern one step ahead. With
  ``activation_sync`` true and a publisher of that topic present, the answer to the state stamped
  t uses the activation stamped t; if it has not arrived, the answer waits (without blocking the
  executor) until it does or ``activation_timeout`` passes, then falls back to the latest value
  with a throttled warning. This is what makes the lockstep loop use exactly A(t_k - t_apex) for
  step k while the pattern node stays off the critical path (see msg_docs/muscle_activation.md).

Parameters: ``fl_model``/``fv_model`` (constant|linear|hill), ``fl_hill_width`` (the MODEL.md
readings), the Table 1 values the force uses (defaults from config/params.yaml), all validated
together at startup (exit status 2 with one line) and on every runtime change (refused with the
reason, or applied from the next state on).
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

from hop_ros.model.errors import ModelInputError
from hop_ros.model.muscle import LAWS, MuscleLaw
from hop_ros.model.params import FL_HILL_WIDTHS, Params, load_params
from hop_ros.interfaces import (ACTIVATION_STAMPED_TOPIC, ACTIVATION_TOPIC, COMMAND_QOS,
                                FORCE_TOPIC, HOPPER_JOINT, MUSCLE_JOINT, STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.common import (StartupError, changed_values, choice_error, declare_bool,
                                  declare_float, declare_string, profile, stamp_ns)

# Table 1 values the muscle force depends on: name -> (range, description). Ranges are wide
# physical bounds; Params checks the finer constraints (signs, Lopt < L0).
TABLE1 = {
    'L0': ((0.1, 10.0), 'Leg rest length [m]; L = min(y, L0).'),
    'Fmax': ((1.0, 1e6), 'Maximum isometric muscle force [N].'),
    'Lopt': ((0.01, 10.0), 'Optimal muscle length [m] (Hill Fl), < L0.'),
    'w': ((0.001, 10.0), 'Width of the Hill force-length relation.'),
    'c': ((-1000.0, -1e-6), 'Curvature of the Hill force-length relation (< 0).'),
    'vmax': ((-100.0, -1e-6), 'Maximum contraction velocity [m/s] (< 0, pushing element).'),
    'K': ((1e-6, 100.0), 'Curvature constant of the Hill force-velocity relation.'),
    'N': ((1e-6, 100.0), 'Eccentric force enhancement of the Hill force-velocity relation.'),
    'k': ((1e-6, 1000.0), 'Slope of the linear force-length relation [1/m].'),
    'mu': ((1e-6, 100.0), 'Slope of the linear force-velocity relation [s/m].'),
}
STAMPED_KEEP = 64  # stamped activations remembered (a few steps ahead/behind is plenty)


class ActuatorNode(Node):

    def __init__(self, **kwargs):
        super().__init__('actuator', **kwargs)
        # config/params.yaml, read once: the base every (re)built law starts from.
        self._base = defaults = load_params()
        self._fl = declare_string(self, 'fl_model', 'hill',
                                  'Force-length law Fl.', choices=LAWS)
        self._fv = declare_string(self, 'fv_model', 'hill',
                                  'Force-velocity law Fv.', choices=LAWS)
        declare_string(self, 'fl_hill_width', defaults.fl_hill_width,
                       'Reading of the Hill force-length width (MODEL.md): touchdown_0.8 '
                       '(Fl(L0) = 0.8), literal (Lopt*w), w_absolute (w).',
                       choices=FL_HILL_WIDTHS)
        for name, ((lo, hi), text) in TABLE1.items():
            declare_float(self, name, getattr(defaults, name), lo, hi, text)
        self._sync = declare_bool(
            self, 'activation_sync', True,
            f'Answer the state stamped t with the activation stamped t from '
            f'{ACTIVATION_STAMPED_TOPIC} when that topic has a publisher (bounded wait).')
        self._timeout = declare_float(
            self, 'activation_timeout', 2.0, 0.0, 60.0,
            'Longest wait [s] for the stamped activation of a state before the latest value '
            'is used instead. Generous: on a loaded machine a process can be descheduled for '
            'tens of ms, and a fallback changes the physics of that step. Use a small value '
            '(or activation_sync false) against a real-time loop.')
        self._activation = declare_float(
            self, 'initial_activation', 0.0, 0.0, 1.0,
            'Activation used until the first valid activation message (read at startup only).',
            read_only=True)
        try:
            self._law = self._build_law({})
        except ModelInputError as exc:
            raise StartupError(str(exc)) from None
        # Compile/load the kernel now, not on the first state.
        self._law.force(0.5, 0.95, -1.0)

        self._stamped: OrderedDict[int, float] = OrderedDict()
        self._pending: JointState | None = None   # a state waiting for its activation
        self._pending_deadline = 0.0
        self.answers = 0

        self._force_msg = JointState(name=[MUSCLE_JOINT], position=[0.0], effort=[0.0])
        self._force_pub = self.create_publisher(JointState, FORCE_TOPIC, profile(COMMAND_QOS))
        self.create_subscription(JointState, STATE_TOPIC, self._on_state, profile(STATE_QOS))
        self.create_subscription(Float64, ACTIVATION_TOPIC, self._on_activation, profile(COMMAND_QOS))
        self._stamped_sub = self.create_subscription(
            JointState, ACTIVATION_STAMPED_TOPIC, self._on_stamped_activation, profile(COMMAND_QOS))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(0.005, self._check_pending)
        self.get_logger().info(f'{self._law.name} actuator ready')

    # -- parameters -------------------------------------------------------------------------

    def _build_law(self, changes: dict) -> MuscleLaw:
        """The law for the current parameters with ``changes`` applied (ModelInputError)."""
        def value(name):
            return changes[name] if name in changes else self.get_parameter(name).value
        for name, choices in (('fl_model', LAWS), ('fv_model', LAWS),
                              ('fl_hill_width', FL_HILL_WIDTHS)):
            error = choice_error(name, value(name), choices)
            if error:
                raise ModelInputError(error)
        params = Params(**{**self._base.to_dict(), 'fl_hill_width': value('fl_hill_width'),
                           **{name: value(name) for name in TABLE1}})
        return MuscleLaw(value('fl_model'), value('fv_model'), params)

    def _validate_parameters(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self._build_law(changed_values(params))
        except ModelInputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        values = changed_values(params)
        self._sync = values.get('activation_sync', self._sync)
        self._timeout = values.get('activation_timeout', self._timeout)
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
        self._activation = a
        pending = self._pending
        if pending is not None and stamp_ns(pending.header.stamp) == ns:
            self._pending = None
            self._answer(pending, a)

    # -- state -> force ---------------------------------------------------------------------

    def _on_state(self, msg: JointState) -> None:
        i = msg.name.index(HOPPER_JOINT) if HOPPER_JOINT in msg.name else 0
        if len(msg.position) <= i or len(msg.velocity) <= i or not (
                math.isfinite(msg.position[i]) and math.isfinite(msg.velocity[i])):
            self.get_logger().error(
                f'{STATE_TOPIC}: position={list(msg.position)!r} velocity='
                f'{list(msg.velocity)!r}: expected finite position and velocity; not answered',
                throttle_duration_sec=1.0)
            return
        if self._sync:
            a = self._stamped.get(stamp_ns(msg.header.stamp))
            if a is None and self._stamped_sub.get_publisher_count() > 0:
                pending = self._pending
                if pending is not None:
                    if pending.header.stamp == msg.header.stamp:
                        return   # the same state re-sent: still waiting for its activation
                    self._answer_late()
                self._pending = msg
                self._pending_deadline = time.monotonic() + self._timeout
                return
            if a is not None:
                self._answer(msg, a)
                return
        self._answer(msg, self._activation)

    def _check_pending(self) -> None:
        if self._pending is not None and time.monotonic() >= self._pending_deadline:
            self._answer_late()

    def _answer_late(self) -> None:
        msg, self._pending = self._pending, None
        self.get_logger().warning(
            f'no {ACTIVATION_STAMPED_TOPIC} for the state at t = '
            f'{stamp_ns(msg.header.stamp) / 1e9:.6f} s within {self._timeout:g} s; using the '
            f'latest activation {self._activation:g}', throttle_duration_sec=2.0)
        self._answer(msg, self._activation)

    def _answer(self, state: JointState, a: float) -> None:
        i = state.name.index(HOPPER_JOINT) if HOPPER_JOINT in state.name else 0
        msg = self._force_msg   # reused: publish serialises at once
        msg.header.stamp = state.header.stamp
        msg.header.frame_id = state.header.frame_id
        msg.position[0] = a
        msg.effort[0] = self._law.force(a, state.position[i], state.velocity[i])
        self._force_pub.publish(msg)
        self.answers += 1


def main(args=None):
    import sys

    from hop_ros.nodes.common import run_node
    sys.exit(run_node(ActuatorNode, args, name='actuator'))


if __name__ == '__main__':
    main()
