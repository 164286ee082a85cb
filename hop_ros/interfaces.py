"""The ROS vocabulary of hop_ros, defined once: names, QoS, event kinds, field layouts, choices.

Plain data with no ROS import, so the suite runner, the bag tools and the tests use the same
definitions as the nodes. :func:`hop_ros.nodes.common.profile` turns a :class:`Qos` into an
rclpy QoSProfile and :func:`hop_ros.bag.metadata.qos_dict` into rosbag2's metadata form. What
each topic carries, and why its QoS is what it is, is in ``msg_docs/``.
"""

from __future__ import annotations

from dataclasses import dataclass

# --- node names ---------------------------------------------------------------------------------
SIMULATOR = 'simulator'
ACTUATOR = 'actuator'
ACTIVATION_PATTERN = 'activation_pattern'
ANALYSIS = 'analysis'
RECORDER = 'recorder'
PLAYER = 'player'
VISUALIZER = 'visualizer'
BRIDGE = 'bridge'
# The hopping loop: what `hop-ros suite` starts.
LOOP_NODES = (SIMULATOR, ACTUATOR, ACTIVATION_PATTERN, ANALYSIS)
SUITE_RUNNER = 'hop_suite'

# --- topics and services ------------------------------------------------------------------------
# Relative names, so a namespace (-r __ns:=/leg2) moves a whole loop; /clock is ROS-wide.
CLOCK_TOPIC = '/clock'
STATE_TOPIC = 'hopper/state'
RUN_INFO_TOPIC = 'hopper/run_info'
APEX_TOPIC = 'hopper/apex'
EVENT_TOPIC = 'hopper/apex_event'
FORCE_TOPIC = 'muscle/force'
ACTIVATION_TOPIC = 'muscle/activation'
ACTIVATION_STAMPED_TOPIC = 'muscle/activation_stamped'
PAIRS_TOPIC = 'analysis/pairs'
RETURN_MAP_TOPIC = 'analysis/return_map'
DIAGNOSTICS_TOPIC = '/diagnostics'
# What viewers read: markers for a 3D panel / RViz, and the joint state robot tools expect
# (joint_state_broadcaster's topic, absolute as ROS has it).
MARKERS_TOPIC = 'hopper/markers'
JOINT_STATES_TOPIC = '/joint_states'
RESET_SERVICE = 'hopper/reset'
# ros2_control's shape: forward_command_controller's input (joint_state_broadcaster's output is
# JOINT_STATES_TOPIC).
CONTROLLER_COMMAND_TOPIC = 'effort_controller/commands'

# Message type of every topic above (rosbag2's "pkg/msg/Name" form).
TOPIC_TYPES = {
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    STATE_TOPIC: 'sensor_msgs/msg/JointState',
    RUN_INFO_TOPIC: 'std_msgs/msg/String',
    APEX_TOPIC: 'std_msgs/msg/Float64',
    EVENT_TOPIC: 'sensor_msgs/msg/JointState',
    FORCE_TOPIC: 'sensor_msgs/msg/JointState',
    ACTIVATION_TOPIC: 'std_msgs/msg/Float64',
    ACTIVATION_STAMPED_TOPIC: 'sensor_msgs/msg/JointState',
    PAIRS_TOPIC: 'std_msgs/msg/Float64MultiArray',
    RETURN_MAP_TOPIC: 'std_msgs/msg/Float64MultiArray',
    DIAGNOSTICS_TOPIC: 'diagnostic_msgs/msg/DiagnosticArray',
    CONTROLLER_COMMAND_TOPIC: 'std_msgs/msg/Float64MultiArray',
    MARKERS_TOPIC: 'visualization_msgs/msg/MarkerArray',
    JOINT_STATES_TOPIC: 'sensor_msgs/msg/JointState',
}
RESET_SERVICE_TYPE = 'std_srvs/srv/Trigger'

# --- frames, joints, event kinds, field layouts -------------------------------------------------
GROUND_FRAME = 'ground'
HOPPER_JOINT = 'hopper'
MUSCLE_JOINT = 'muscle'
ACTIVATION_JOINT = 'activation'
APEX_EVENT = 'apex'
RELEASE_EVENT = 'release'
EVENT_KINDS = (APEX_EVENT, RELEASE_EVENT)
PAIR_FIELDS = ('y_n', 'y_next')
RETURN_MAP_FIELDS = ('n', 'S', 'yfix', 'S_stderr', 'r2', 'spread')


# --- QoS ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Qos:
    """A QoS profile as plain data: history depth, reliability, durability."""

    depth: int
    reliable: bool = True
    transient_local: bool = False


# The per-step topics are volatile: a passive listener that joins late has no use for old
# states. The depth is for listeners that drain slower than a burst of the loop (a recorder).
STATE_QOS = Qos(depth=1000)
# For a subscriber that acts on the newest sample only (a viewer; a pattern node with a lead,
# which must not fall behind on old states): one not yet taken is replaced by the next.
LATEST_ONLY_QOS = Qos(depth=1)
# One answer per state: a deep queue would only hold stale answers the simulator ignores.
COMMAND_QOS = Qos(depth=10)
# How many steps ahead activation_pattern may publish (its `lead_steps`; the suite in realtime
# uses REALTIME_LEAD of hop_ros.suite.config).
MAX_LEAD_STEPS = 200
# The activation for the coming steps: durable, so an actuator whose subscription matches a
# moment after the pattern node published still gets the value for its state (all of a lead).
ACTIVATION_STAMPED_QOS = Qos(depth=MAX_LEAD_STEPS + 16, transient_local=True)
# Events (apex, release, pairs, return map) are rare and each one matters: durable, and deep
# enough to hold a whole run's, so a subscriber that joins late (a recorder, a viewer, the
# suite's own observer) still receives every event since the start. A run of the suite is
# limited to MAX_RUN_HOPS apexes, i.e. fewer events than this.
EVENT_DEPTH = 10_000
EVENT_QOS = Qos(depth=EVENT_DEPTH, transient_local=True)
MAX_RUN_HOPS = 5_000
# The run's description: one durable sample, the latest.
RUN_INFO_QOS = Qos(depth=1, transient_local=True)
# Its readers hear several writers (their own simulator, another run's, a player): with depth 1
# a sample that came before the executor took the one ahead of it replaced it. A simulator
# started beside an older run lost that run's description so, under its own, and ran.
RUN_INFO_READER_QOS = Qos(depth=64, transient_local=True)
# How long a new participant looks for another run in its domain before it starts one (the
# runner before its nodes, the simulator before its first release). Discovery on loopback took
# 0.05-0.25 s on an idle machine; under load it takes longer, so a run found later still loses.
DISCOVERY_WINDOW = 1.0  # [s]
DIAGNOSTICS_QOS = Qos(depth=10)
# The picture of the hopper: the latest one durable, so a viewer that opens after a run ended
# still shows its final state (a volatile RViz/Foxglove subscriber is compatible with it).
MARKERS_QOS = Qos(depth=1, transient_local=True)
# Decimated to a viewer's rate: a shallow queue, nothing of it matters once newer arrived.
JOINT_STATES_QOS = Qos(depth=10)
# Foxglove WebSocket (the bridge node): the port Foxglove's app and foxglove_bridge default to.
FOXGLOVE_PORT = 8765

# The QoS each topic is published with (what msg_docs/ states; a test checks it does).
TOPIC_QOS = {
    CLOCK_TOPIC: STATE_QOS, STATE_TOPIC: STATE_QOS, FORCE_TOPIC: COMMAND_QOS,
    ACTIVATION_TOPIC: COMMAND_QOS, ACTIVATION_STAMPED_TOPIC: ACTIVATION_STAMPED_QOS,
    APEX_TOPIC: EVENT_QOS, EVENT_TOPIC: EVENT_QOS, RUN_INFO_TOPIC: RUN_INFO_QOS,
    PAIRS_TOPIC: EVENT_QOS, RETURN_MAP_TOPIC: EVENT_QOS, DIAGNOSTICS_TOPIC: DIAGNOSTICS_QOS,
    CONTROLLER_COMMAND_TOPIC: COMMAND_QOS, MARKERS_TOPIC: MARKERS_QOS,
    JOINT_STATES_TOPIC: JOINT_STATES_QOS,
}

# The topics the suite publishes (the recorder's default selection); 'analysis/*' is a glob.
SUITE_TOPICS = (CLOCK_TOPIC, STATE_TOPIC, RUN_INFO_TOPIC, APEX_TOPIC, EVENT_TOPIC,
                ACTIVATION_TOPIC, FORCE_TOPIC, DIAGNOSTICS_TOPIC, 'analysis/*', MARKERS_TOPIC,
                JOINT_STATES_TOPIC)

# --- choices (the muscle laws are the model's: hop_ros.model.muscle.LAWS) ---------------------
MODES = ('lockstep', 'realtime')
# Where the actuator takes the activation of a state from: the value stamped for its step
# (waiting for it), that value when a publisher of it exists, or the latest muscle/activation.
ACTIVATION_SOURCES = ('stamped', 'auto', 'latest')
# How a muscle-force command travels (hop_ros.nodes.command): ours, or ros2_control's.
COMMAND_FORMS = ('joint_state', 'float64_multi_array')
EXECUTORS = ('events', 'single')
COMPRESSIONS = ('none', 'zstd', 'lz4')
# The player's replay order, as `ros2 bag play --message-order`: by log (receive) time, or by
# publish (send) time.
MESSAGE_ORDERS = ('received', 'sent')
