"""The visualizer's markers and /joint_states, and the Foxglove layout against a recorded run.

In-process tests drive the node with hand-made states over real DDS. The recorded run is the
loop's node processes (simulator, actuator, activation_pattern, analysis, visualizer; their
config files) plus the recorder, in a domain of its own; the layout test checks every topic and
field path of config/foxglove/hop_ros.json against the decoded messages of that bag.
"""

from __future__ import annotations

import json
import re
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from _processes import ROOT, Processes  # noqa: E402
from _suite_helpers import spin_until  # noqa: E402
from hop_ros import rosenv  # noqa: E402
from hop_ros.bag.reader import bag_topics, read_bag  # noqa: E402
from hop_ros.interfaces import (EVENT_TOPIC, FORCE_TOPIC, JOINT_STATES_TOPIC,  # noqa: E402
                                MARKERS_TOPIC, PAIRS_TOPIC, STATE_TOPIC, TOPIC_TYPES)
from hop_ros.model.params import load_params  # noqa: E402
from hop_ros.nodes.common import profile, stamp_ns, time_msg  # noqa: E402
from hop_ros.interfaces import COMMAND_QOS, STATE_QOS  # noqa: E402
from hop_ros.nodes.visualizer import (FOOT_NS, GROUND_NS, LABEL_NS, LEG_NS, MASS_NS,  # noqa: E402
                                      NAMESPACES, VisualizerNode, leg_color)

WAIT = 30.0
LAYOUT = ROOT / 'config' / 'foxglove' / 'hop_ros.json'
PARAMS = load_params()
RATE = 20.0


class Viewer(rclpy.node.Node):
    """What RViz's MarkerArray display subscribes with (reliable, volatile), plus /joint_states."""

    def __init__(self, context):
        super().__init__('viewer', context=context)
        self.arrays: list[tuple[float, MarkerArray]] = []
        self.joints: list[JointState] = []
        self.create_subscription(MarkerArray, MARKERS_TOPIC,
                                 lambda m: self.arrays.append((time.monotonic(), m)),
                                 QoSProfile(depth=10))
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self.joints.append,
                                 QoSProfile(depth=10))
        self.state_pub = self.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self.force_pub = self.create_publisher(JointState, FORCE_TOPIC, profile(COMMAND_QOS))

    def send(self, k: int, y: float, v: float = 0.0, ground: float = 0.0, force: float = 0.0):
        stamp = time_msg(k * 1_000_000)
        self.force_pub.publish(JointState(name=['muscle'], effort=[force], position=[0.5]))
        state = JointState(name=['hopper'], position=[y], velocity=[v], effort=[ground])
        state.header.stamp = stamp
        state.header.frame_id = 'ground'
        self.state_pub.publish(state)

    def last_mass_z(self) -> float | None:
        return parts(self.arrays[-1][1])[MASS_NS].pose.position.z if self.arrays else None


def parts(array: MarkerArray) -> dict[str, Marker]:
    return {m.ns: m for m in array.markers if m.action == Marker.ADD}


@pytest.fixture
def drawn(ros_context):
    """(viewer, executor, make) -- make(**params) adds a VisualizerNode to the executor."""
    viewer = Viewer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(viewer)
    nodes = [viewer]

    def make(**params):
        node = VisualizerNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
        executor.add_node(node)
        nodes.append(node)
        assert spin_until(executor, lambda: viewer.state_pub.get_subscription_count() >= 1
                          and viewer.count_publishers(MARKERS_TOPIC) >= 1, WAIT)
        return node
    try:
        yield viewer, executor, make
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def test_markers_show_mass_leg_and_ground_in_frame_ground(drawn):
    viewer, executor, make = drawn
    make(rate=RATE)
    half = PARAMS.Fmax / 2
    viewer.send(400, y=0.8, v=-0.5, ground=1234.0, force=half)          # stance
    assert spin_until(executor, lambda: viewer.last_mass_z() == 0.8
                      and viewer.joints and viewer.joints[-1].position[0] == 0.8, WAIT)
    first = viewer.arrays[0][1]
    assert first.markers[0].action == Marker.DELETEALL    # a viewer's stale markers go first
    array = viewer.arrays[-1][1]
    m = parts(array)
    assert sorted(m) == sorted(NAMESPACES)
    for marker in m.values():
        assert marker.header.frame_id == 'ground' and marker.frame_locked
        assert marker.id == 0 and marker.lifetime.sec == 0 and marker.lifetime.nanosec == 0
        assert marker.pose.orientation.w == 1.0
        assert stamp_ns(marker.header.stamp) == 400 * 1_000_000
    # The leg stands on the ground (contact point z = 0) and reaches the mass.
    assert m[LEG_NS].type == Marker.CYLINDER
    assert m[LEG_NS].pose.position.z == pytest.approx(0.4)
    assert m[LEG_NS].scale.z == pytest.approx(0.8)
    assert m[FOOT_NS].pose.position.z == 0.0
    got = (m[LEG_NS].color.r, m[LEG_NS].color.g, m[LEG_NS].color.b, m[LEG_NS].color.a)
    assert got == pytest.approx(leg_color(half, PARAMS.Fmax), abs=1e-6)
    assert m[GROUND_NS].pose.position.z + m[GROUND_NS].scale.z / 2 == pytest.approx(0.0)
    assert '0.800 m' in m[LABEL_NS].text
    joint = viewer.joints[-1]
    assert joint.name == ['hopper'] and stamp_ns(joint.header.stamp) == 400 * 1_000_000
    assert (joint.position[0], joint.velocity[0], joint.effort[0]) == (0.8, -0.5, 1234.0)

    viewer.send(900, y=1.3, force=0.0)                                    # flight
    assert spin_until(executor, lambda: viewer.last_mass_z() == 1.3, WAIT)
    m = parts(viewer.arrays[-1][1])
    # The leg hangs at its rest length below the mass; no force: the idle colour.
    assert m[FOOT_NS].pose.position.z == pytest.approx(1.3 - PARAMS.L0)
    assert m[LEG_NS].scale.z == pytest.approx(PARAMS.L0)
    got = (m[LEG_NS].color.r, m[LEG_NS].color.g, m[LEG_NS].color.b, m[LEG_NS].color.a)
    assert got == pytest.approx(leg_color(0.0, PARAMS.Fmax), abs=1e-6)
    assert all(a.markers[0].action == Marker.ADD for _, a in viewer.arrays[1:])


def test_at_most_rate_pictures_per_second_and_the_last_state_is_shown(drawn):
    viewer, executor, make = drawn
    make(rate=RATE)
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < 1.5:       # a loop far faster than the picture rate
        viewer.send(k, y=1.0 + 1e-5 * k)
        executor.spin_once(timeout_sec=0)
        k += 1
    last = 1.0 + 1e-5 * (k - 1)
    assert spin_until(executor, lambda: viewer.last_mass_z() == last, WAIT)
    span = viewer.arrays[-1][0] - t0
    assert k > 5 * len(viewer.arrays)                      # the states did come far faster
    assert len(viewer.arrays) <= RATE * span + 2, (len(viewer.arrays), span)
    # No new picture without a new state.
    count = len(viewer.arrays)
    executor.spin_until_future_complete(rclpy.task.Future(), timeout_sec=3 / RATE)
    assert len(viewer.arrays) == count


def test_joint_states_off(drawn):
    viewer, executor, make = drawn
    make(joint_states=False)
    viewer.send(1, y=1.1)
    assert spin_until(executor, lambda: viewer.last_mass_z() == 1.1, WAIT)
    assert viewer.count_publishers(JOINT_STATES_TOPIC) == 0 and not viewer.joints


def test_bad_params_file_is_one_line_and_exit_2(node_proc, spawn, tmp_path):
    proc = node_proc('visualizer', '-p', f'params_file:={tmp_path / "missing.yaml"}')
    assert proc.wait(WAIT) == 2
    lines = [ln for ln in spawn.output(proc).splitlines() if ln.strip()]
    assert len(lines) == 1 and 'missing.yaml' in lines[0], lines


# --- a recorded run -----------------------------------------------------------------------

HOPS = 8


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory):
    """The bag of a finished lockstep run recorded with the visualizer running."""
    base = tmp_path_factory.mktemp('visualized_run')
    bag = base / 'bag'
    procs = Processes(base)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=procs.domain)
    watcher = rclpy.create_node('recorder_watcher', context=context,
                                start_parameter_services=False)
    gate = None
    try:
        procs.node('actuator', '-p', 'activation_source:=stamped')
        procs.node('activation_pattern')
        procs.node('analysis', '-p', 'min_pairs:=1', '-p', 'fit_halfwidth:=0.0')
        procs.node('visualizer')
        procs.node('recorder', params_file=False, args=('-o', str(bag)))
        # The run starts once the recorder follows the writers it checks (its readers live on a
        # helper node, so the simulator cannot wait for them by name; it waits for the gate, a
        # node of the test's own that subscribes to hopper/state then): on a busy machine the
        # recorder's discovery can take longer than the whole run.
        sim = procs.node('simulator', '-p', f'max_hops:={HOPS}', '-p', 'wait_for_nodes:='
                         f'[actuator, activation_pattern, analysis, visualizer, {GATE}]')
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(watcher)
        assert spin_until(executor, lambda: _recorder_follows(watcher, RECORDED), WAIT), \
            procs.outputs()
        gate = rclpy.create_node(GATE, context=context, start_parameter_services=False)
        gate.create_subscription(JointState, f'/{STATE_TOPIC}', lambda _m: None, 1)  # the start
        assert sim.wait(WAIT * 2) == 0, procs.outputs()
        # The writers stop first: on SIGINT each waits until every reader (the recorder, which
        # may have matched a durable writer late) has acknowledged its events.
        writers = ['actuator', 'activation_pattern', 'analysis', 'visualizer']
        assert rosenv.stop_all([procs.procs[n] for n in writers]) == [0] * 4, procs.outputs()
    finally:
        # The recorder drains what DDS delivered before it closes the bag (SIGINT).
        codes = procs.stop_all()
        for node in (gate, watcher):
            if node is not None:
                node.destroy_node()
        context.try_shutdown()
    assert codes['recorder'] == 0, procs.outputs()
    return bag


GATE = 'recorder_gate'
RECORDED = [f'/{t}' for t in (STATE_TOPIC, FORCE_TOPIC, MARKERS_TOPIC, EVENT_TOPIC,
                              PAIRS_TOPIC)] + [JOINT_STATES_TOPIC]


def _recorder_follows(node, topics) -> bool:
    """Whether the recorder's readers subscribe to every one of ``topics``."""
    return all(any(i.node_name.startswith('_recorder_readers')
                   for i in node.get_subscriptions_info_by_topic(t)) for t in topics)


def _by_stamp(bag, topic):
    return {stamp_ns(m.decode().header.stamp): m.decode() for m in read_bag(bag, topics=[topic])}


def test_recorded_run_has_markers_and_joint_states_of_the_states(recorded_run):
    types = {t.name: t.type_name for t in bag_topics(recorded_run)}
    assert types[f'/{MARKERS_TOPIC}'] == TOPIC_TYPES[MARKERS_TOPIC]
    assert types[JOINT_STATES_TOPIC] == TOPIC_TYPES[JOINT_STATES_TOPIC]
    states = _by_stamp(recorded_run, f'/{STATE_TOPIC}')
    joints = _by_stamp(recorded_run, JOINT_STATES_TOPIC)
    arrays = [m.decode() for m in read_bag(recorded_run, topics=[f'/{MARKERS_TOPIC}'])]
    # The run does not wait for the recorder: its readers match each writer in their own time,
    # so a picture (or joint state) may precede the first state recorded. From that state on,
    # every picture is of a state the simulator published.
    first = min(states)
    arrays = [a for a in arrays if stamp_ns(a.markers[0].header.stamp) >= first]
    joints = {stamp: joint for stamp, joint in joints.items() if stamp >= first}
    assert len(arrays) >= 5 and len(joints) >= 5
    for array in arrays:
        m = {mk.ns: mk for mk in array.markers if mk.action == Marker.ADD}
        stamp = stamp_ns(m[MASS_NS].header.stamp)
        state = states[stamp]
        y = state.position[0]
        assert m[MASS_NS].pose.position.z == y
        assert m[FOOT_NS].pose.position.z == max(0.0, y - PARAMS.L0)
    for stamp, joint in joints.items():
        state = states[stamp]
        assert list(joint.name) == ['hopper']
        assert (joint.position[0], joint.velocity[0], joint.effort[0]) == (
            state.position[0], state.velocity[0], state.effort[0])
    # Some pictures are of the stance (a leg with force): the run was drawn, not only its start.
    assert any(j.effort[0] > 0 for j in joints.values())


def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def _layout_paths(layout) -> set[str]:
    paths = set()
    for config in layout['configById'].values():
        paths.update(p['value'] for p in config.get('paths', []))
        if config.get('xAxisPath'):
            paths.add(config['xAxisPath']['value'])
    return paths


def test_layout_places_every_panel_once():
    layout = json.loads(LAYOUT.read_text())
    leaves = _leaves(layout['layout'])
    assert sorted(leaves) == sorted(layout['configById']) and len(set(leaves)) == len(leaves)
    assert {p.split('!')[0] for p in leaves} == {'3D', 'Plot'}
    three_d = layout['configById']['3D!hopper']
    assert three_d['followTf'] == 'ground' and three_d['topics'][f'/{MARKERS_TOPIC}']['visible']


_PATH = re.compile(r'^(/[^.]+)\.(.+)$')
_STEP = re.compile(r'([A-Za-z_]\w*)(?:\[(\d+)\])?')


def _resolve(msg, field_path: str):
    value = msg
    for part in field_path.split('.'):
        name, index = _STEP.fullmatch(part).groups()
        value = getattr(value, name)
        if index is not None:
            value = value[int(index)]
    return value


def test_foxglove_layout_paths_exist_in_a_recorded_run(recorded_run):
    layout = json.loads(LAYOUT.read_text())
    topics = {t.name for t in bag_topics(recorded_run)}
    wanted = _layout_paths(layout)
    assert wanted
    for path in sorted(wanted):
        topic, field_path = _PATH.fullmatch(path).groups()
        assert topic in topics, f'{path}: topic not in the bag (has {sorted(topics)})'
        values = []
        for m in read_bag(recorded_run, topics=[topic]):
            try:
                values.append(_resolve(m.decode(), field_path))
            except (AttributeError, IndexError):
                pass
        assert values, f'{path}: no message of {topic} has {field_path}'
        assert all(isinstance(v, float) and np.isfinite(v) for v in values), path
    for topic in layout['configById']['3D!hopper']['topics']:
        assert topic in topics


def test_plot_of_the_recorded_run_pairs_apexes_as_the_analysis_node(recorded_run, tmp_path):
    from hop_ros.plot import plot_run, read_run
    data = read_run(recorded_run)
    # In the order they were published (a pair the recorder got by repair is logged late).
    live = [list(m.decode().data) for m in sorted(
        read_bag(recorded_run, topics=['/analysis/pairs']), key=lambda m: m.publish_time_ns)]
    assert [[x, y] for x, y, _ in data.pairs] == live and len(live) == HOPS
    assert [p[2] for p in data.pairs] == [True] + [False] * (HOPS - 1)   # after the one drop
    out = plot_run(data, tmp_path / 'run.png')
    assert out.read_bytes()[:4] == b'\x89PNG'
