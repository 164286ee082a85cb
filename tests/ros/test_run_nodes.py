"""The end of a node process (hop_ros.nodes.common.run_nodes): its bounded wait for readers.

A run that ends by itself waits up to FLUSH_BOUND for every reader to acknowledge what it
published. The suite stops a finished run's nodes at once, so a stop signal often lands in
that wait; it must not cut it short (a stress round's recorder lacked a run's last events).
"""

from __future__ import annotations

import os
import signal
import sys
import textwrap

import pytest

pytest.importorskip('rclpy')

from _suite_helpers import child_env, wait_for_text  # noqa: E402

# A node that publishes a burst of durable events once a reader has matched and the test says
# go (a file), then ends its run, as the simulator does after its last apex.
BURST_NODE = textwrap.dedent('''
    import os, sys
    from rclpy.node import Node
    from rclpy.task import Future
    from std_msgs.msg import Float64
    from hop_ros.interfaces import EVENT_QOS
    from hop_ros.nodes.common import profile, run_node

    class Burst(Node):
        def __init__(self):
            super().__init__('burst')
            self.done = Future()
            self.pub = self.create_publisher(Float64, 'burst/events', profile(EVENT_QOS))
            self.timer = self.create_timer(0.05, self.tick)

        def tick(self):
            if self.pub.get_subscription_count() < 1:
                return
            print('matched', flush=True)
            if not os.path.exists(sys.argv[1]):
                return
            self.timer.cancel()
            for i in range(100):
                self.pub.publish(Float64(data=float(i)))
            print('published', flush=True)
            self.done.set_result(None)

    sys.exit(run_node(Burst, sys.argv[:1], name='burst'))
''')

READER = textwrap.dedent('''
    import rclpy
    from std_msgs.msg import Float64
    from hop_ros.interfaces import EVENT_QOS
    from hop_ros.nodes.common import profile
    rclpy.init()
    node = rclpy.create_node('slow_reader')
    node.create_subscription(Float64, 'burst/events', lambda m: None, profile(EVENT_QOS))
    print('ready', flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
''')


def test_a_stop_signal_does_not_cut_the_end_of_run_wait_short(spawn, tmp_path):
    go = tmp_path / 'go'
    env = child_env(spawn.env)
    reader = spawn([sys.executable, '-c', READER], name='reader', env=env)
    assert wait_for_text(spawn, reader, 'ready', 60), spawn.output(reader)
    writer = spawn([sys.executable, '-c', BURST_NODE, str(go)], name='burst', env=env)
    assert wait_for_text(spawn, writer, 'matched', 60), spawn.output(writer)
    # A stopped reader acknowledges nothing: the writer's wait can only end at its bound.
    os.kill(reader.pid, signal.SIGSTOP)
    try:
        go.touch()
        assert wait_for_text(spawn, writer, 'published', 30), spawn.output(writer)
        writer.send_signal(signal.SIGINT)     # as the suite stops a finished run
        assert spawn.wait(writer, 30) == 0, spawn.output(writer)
    finally:
        os.kill(reader.pid, signal.SIGCONT)
    out = spawn.output(writer)
    # The wait ran to its bound, and said so; an interrupted one ends with neither.
    assert 'not every reader had acknowledged the last messages' in out, out
    assert 'Traceback' not in out, out


# A node that says, in its first callback, how many objects the process froze at its start and
# how many a full collection would still traverse.
GC_PROBE_NODE = textwrap.dedent('''
    import gc, sys
    from rclpy.node import Node
    from rclpy.task import Future
    from hop_ros.nodes.common import run_node

    class Probe(Node):
        def __init__(self):
            super().__init__('gc_probe')
            self.done = Future()
            self.timer = self.create_timer(0.01, self.tick)

        def tick(self):
            self.timer.cancel()
            print(f'frozen {gc.get_freeze_count()} tracked {len(gc.get_objects())}', flush=True)
            self.done.set_result(None)

    sys.exit(run_node(Probe, sys.argv[:1], name='gc_probe'))
''')


def test_a_node_spins_with_its_startup_objects_frozen(spawn):
    """The first full collection of a node's process traversed every object its imports left:
    30-110 ms beside a busy core, early in a run, where a realtime pattern node fell more than
    its 100 ms lead behind (234 answers in a row without their own activation). run_nodes
    collects and freezes them before it builds the nodes, so a collection in the run traverses
    only what the nodes made (this probe imports little: 29,000 frozen and 4,800 made after on
    Kilted, 20,500 and 12,100 on Jazzy, whose node makes more)."""
    proc = spawn([sys.executable, '-c', GC_PROBE_NODE], name='gc_probe',
                 env=child_env(spawn.env))
    assert spawn.wait(proc, 60) == 0, spawn.output(proc)
    line = [x for x in spawn.output(proc).splitlines() if x.startswith('frozen ')]
    assert len(line) == 1, spawn.output(proc)
    frozen, tracked = (int(x) for x in line[0].split()[1::2])
    assert frozen > tracked, line


# A node that gets a Ctrl-C while it is being built (sent by itself, at its ready line), then
# has an end of run to finish, as the recorder drains and closes its bag.
CTRL_C_AT_START_NODE = textwrap.dedent('''
    import os, signal, sys
    from rclpy.node import Node
    from hop_ros.nodes.common import run_node

    class Interrupted(Node):
        def __init__(self):
            super().__init__('interrupted')
            self.get_logger().info('ready')
            os.kill(os.getpid(), signal.SIGINT)
            self.timer = self.create_timer(0.01, lambda: None)

        def finish_run(self, executor):
            print('end of run finished', flush=True)

    sys.exit(run_node(Interrupted, sys.argv[:1], name='interrupted'))
''')


def test_a_ctrl_c_while_the_nodes_are_built_still_stops_cleanly(spawn):
    """A stop signal that comes while a node is built (a test sends it at the ready line) is
    held until the spin, which it then ends at once with the whole clean stop. Raised as a
    KeyboardInterrupt there instead, it skipped the end of run; in a stress round two such
    Ctrl-Cs were lost and their nodes (the bridge, the recorder) ran on."""
    proc = spawn([sys.executable, '-c', CTRL_C_AT_START_NODE], name='interrupted',
                 env=child_env(spawn.env))
    assert spawn.wait(proc, 60) == 0, spawn.output(proc)
    out = spawn.output(proc)
    assert 'end of run finished' in out and 'Traceback' not in out, out
