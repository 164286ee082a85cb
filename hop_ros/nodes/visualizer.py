"""visualizer: the hopper as markers for a 3D view (Foxglove, RViz) and as ``/joint_states``.

A passive listener of the loop: the ``hopper/state`` and ``muscle/force`` callbacks only keep the
latest sample, as raw bytes deserialised only when drawn (depth 1: a KEEP_LAST publisher never
waits for this node; reliable, so the last sample of a run is never lost). A timer on the
*steady* wall clock -- never the simulation clock, which runs faster than real time in
lockstep -- publishes at most ``rate`` Hz, and only when a new state came in since the last
picture, so the final state of a run is always the last one shown.

``hopper/markers`` (visualization_msgs/MarkerArray, frame ``ground``, z up): the ground, the leg
from its contact point to the mass (coloured by the muscle force), the contact point, the mass,
and a text label. See msg_docs/hopper_markers.md for why the markers are frame-locked, live
forever (lifetime 0) and keep one namespace/id each, so that Foxglove's 3D panel and RViz show
them with the fixed/display frame set to ``ground`` and nothing else configured.

``/joint_states`` (sensor_msgs/JointState): joint ``hopper`` (prismatic: position y, velocity,
effort = ground force), decimated with the markers; ``joint_states:=false`` turns it off (for a
graph where another node, e.g. a ros2_control-shaped simulator, already publishes it).
"""

from __future__ import annotations

import math
import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hop_ros.interfaces import (FORCE_TOPIC, GROUND_FRAME, HOPPER_JOINT, JOINT_STATES_QOS,
                                JOINT_STATES_TOPIC, LATEST_ONLY_QOS, MARKERS_QOS, MARKERS_TOPIC,
                                STATE_TOPIC)
from hop_ros.nodes.common import declare_bool, declare_float, profile, run_node
from hop_ros.nodes.model_params import declare_model_params

MAX_RATE = 60.0  # [Hz] of wall time: a display refreshes no faster
# One namespace per part (each id 0), so RViz's and Foxglove's marker trees can toggle them.
GROUND_NS, LEG_NS, FOOT_NS, MASS_NS, LABEL_NS = 'ground', 'leg', 'foot', 'mass', 'label'
NAMESPACES = (GROUND_NS, LEG_NS, FOOT_NS, MASS_NS, LABEL_NS)

# Geometry [m] and colours (RGBA) of the picture.
GROUND_SIZE = (1.0, 1.0, 0.02)
LEG_DIAMETER = 0.04
FOOT_DIAMETER = 0.07
MASS_DIAMETER = 0.2
LABEL_HEIGHT = 0.07
LABEL_OFFSET = 0.25
GROUND_RGBA = (0.45, 0.45, 0.45, 1.0)
MASS_RGBA = (0.85, 0.85, 0.9, 1.0)
FOOT_CONTACT_RGBA = (0.2, 0.8, 0.3, 1.0)
FOOT_FLIGHT_RGBA = (0.6, 0.6, 0.6, 1.0)
LABEL_RGBA = (1.0, 1.0, 1.0, 1.0)
LEG_IDLE_RGBA = (0.25, 0.45, 0.9, 1.0)   # no muscle force
LEG_FULL_RGBA = (0.9, 0.15, 0.1, 1.0)    # max_force and above


def leg_color(force: float, max_force: float) -> tuple[float, float, float, float]:
    """The leg's colour: LEG_IDLE_RGBA at zero force, LEG_FULL_RGBA at ``max_force`` (linear)."""
    s = force / max_force if math.isfinite(force) and max_force > 0 else 0.0
    s = min(max(s, 0.0), 1.0)
    return tuple(a + s * (b - a) for a, b in zip(LEG_IDLE_RGBA, LEG_FULL_RGBA))


def contact_height(y: float, rest_length: float) -> float:
    """Where the leg's lower end is: on the ground in stance, hanging at L0 below the mass else."""
    return max(0.0, y - rest_length)


class VisualizerNode(Node):

    def __init__(self, **kwargs):
        super().__init__('visualizer', **kwargs)
        rate = declare_float(self, 'rate', 30.0, 0.1, MAX_RATE,
                             'Most pictures per second of wall time (markers and /joint_states).',
                             read_only=True)
        self._joint_states = declare_bool(
            self, 'joint_states', True,
            'Also publish /joint_states (off when another node of the graph publishes it).',
            read_only=True)
        max_force = declare_float(self, 'max_force', 0.0, 0.0, 1e7,
                                  'Muscle force [N] drawn in the full colour; 0 = Fmax.',
                                  read_only=True)
        # The simulator's physics (L0 for the leg, Fmax for the colour), by the same road.
        params = declare_model_params(self, read_only=True)
        self._L0 = params.L0
        self._max_force = max_force or params.Fmax

        self._state: bytes | None = None         # latest hopper/state (CDR)
        self._force: bytes | None = None         # latest muscle/force (CDR)
        self._force_value = 0.0                  # its muscle force [N]
        self._fresh = False                      # a state came in since the last picture
        self._cleared = False                    # the first picture starts with DELETEALL
        self._markers = self._make_markers()
        self._joint_msg = JointState(name=[HOPPER_JOINT], position=[0.0], velocity=[0.0],
                                     effort=[0.0])

        self._marker_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, profile(MARKERS_QOS))
        self._joint_pub = (self.create_publisher(JointState, JOINT_STATES_TOPIC,
                                                 profile(JOINT_STATES_QOS))
                           if self._joint_states else None)
        self.create_subscription(JointState, STATE_TOPIC, self._on_state,
                                 profile(LATEST_ONLY_QOS), raw=True)
        self.create_subscription(JointState, FORCE_TOPIC, self._on_force,
                                 profile(LATEST_ONLY_QOS), raw=True)
        self.create_timer(1.0 / rate, self._draw, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'drawing {STATE_TOPIC} on {MARKERS_TOPIC} (frame {GROUND_FRAME}, L0 = '
            f'{self._L0:g} m) at <= {rate:g} Hz' +
            (f', and on {JOINT_STATES_TOPIC}' if self._joint_states else ''))

    # -- the cheap side: called at the loop's rate ---------------------------------------------

    def _on_state(self, data: bytes) -> None:
        self._state = data
        self._fresh = True

    def _on_force(self, data: bytes) -> None:
        self._force = data

    # -- the picture: at most `rate` Hz ---------------------------------------------------------

    def _draw(self) -> None:
        if not self._fresh:
            return
        self._fresh = False
        msg = deserialize_message(self._state, JointState)
        if self._force is not None:
            force = deserialize_message(self._force, JointState)
            if len(force.effort):
                self._force_value = float(force.effort[0])
        if not (len(msg.position) and math.isfinite(msg.position[0])):
            self.get_logger().warning(
                f'{STATE_TOPIC}: position={list(msg.position)!r}: expected [y] with a finite '
                f'height; not drawn', throttle_duration_sec=5.0)
            return
        y = float(msg.position[0])
        v = float(msg.velocity[0]) if len(msg.velocity) else math.nan
        ground_force = float(msg.effort[0]) if len(msg.effort) else math.nan
        self._marker_pub.publish(self._picture(msg.header.stamp, y, ground_force))
        if self._joint_pub is not None:
            joint = self._joint_msg
            joint.header.stamp = msg.header.stamp
            joint.position[0], joint.velocity[0], joint.effort[0] = y, v, ground_force
            self._joint_pub.publish(joint)

    def _make_markers(self) -> dict[str, Marker]:
        shapes = {GROUND_NS: Marker.CUBE, LEG_NS: Marker.CYLINDER, FOOT_NS: Marker.SPHERE,
                  MASS_NS: Marker.SPHERE, LABEL_NS: Marker.TEXT_VIEW_FACING}
        markers = {}
        for ns, shape in shapes.items():
            m = Marker(ns=ns, id=0, type=shape, action=Marker.ADD, frame_locked=True)
            m.header.frame_id = GROUND_FRAME
            m.pose.orientation.w = 1.0  # identity; a zero quaternion is invalid for RViz
            markers[ns] = m
        ground = markers[GROUND_NS]
        ground.scale.x, ground.scale.y, ground.scale.z = GROUND_SIZE
        ground.pose.position.z = -GROUND_SIZE[2] / 2.0   # its top face is the ground, z = 0
        _rgba(ground, GROUND_RGBA)
        leg = markers[LEG_NS]
        leg.scale.x = leg.scale.y = LEG_DIAMETER
        markers[FOOT_NS].scale.x = markers[FOOT_NS].scale.y = markers[FOOT_NS].scale.z = \
            FOOT_DIAMETER
        mass = markers[MASS_NS]
        mass.scale.x = mass.scale.y = mass.scale.z = MASS_DIAMETER
        _rgba(mass, MASS_RGBA)
        label = markers[LABEL_NS]
        label.scale.z = LABEL_HEIGHT
        _rgba(label, LABEL_RGBA)
        return markers

    def _picture(self, stamp, y: float, ground_force: float) -> MarkerArray:
        m = self._markers
        foot_z = contact_height(y, self._L0)
        leg = m[LEG_NS]
        # A cylinder is centred on its pose, its axis along z: from the contact point to the mass.
        leg.pose.position.z = (foot_z + y) / 2.0
        leg.scale.z = max(y - foot_z, 1e-6)
        _rgba(leg, leg_color(self._force_value, self._max_force))
        m[FOOT_NS].pose.position.z = foot_z
        _rgba(m[FOOT_NS], FOOT_CONTACT_RGBA if foot_z == 0.0 else FOOT_FLIGHT_RGBA)
        m[MASS_NS].pose.position.z = y
        label = m[LABEL_NS]
        label.pose.position.z = y + LABEL_OFFSET
        label.text = f'y {y:.3f} m   F {self._force_value:.0f} N   ground {ground_force:.0f} N'
        for marker in m.values():
            marker.header.stamp = stamp
        markers = list(m.values())
        if not self._cleared:
            # Whatever an earlier visualizer left in a viewer goes first (a bag replayed from
            # its start, too).
            self._cleared = True
            clear = Marker(action=Marker.DELETEALL)
            clear.header.frame_id = GROUND_FRAME
            clear.header.stamp = stamp
            markers.insert(0, clear)
        return MarkerArray(markers=markers)


def _rgba(marker: Marker, rgba) -> None:
    marker.color.r, marker.color.g, marker.color.b, marker.color.a = (float(c) for c in rgba)


def main(args=None):
    sys.exit(run_node(VisualizerNode, args, name='visualizer'))


if __name__ == '__main__':
    main()
