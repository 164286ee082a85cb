"""The lockstep loop against the core: same apexes as the sampled-control mode, deterministic.

simulator + actuator + activation_pattern over real DDS. Multi-process (python -m, the default
config files) for the headline comparison; composed in one process (EventsExecutor, as the
benchmark runs them) for the rest, which is quicker to start.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hop_ros.model.batch import sampled_hops, simulate_cycles  # noqa: E402
from hop_ros.nodes.activation_pattern import ActivationPatternNode  # noqa: E402
from hop_ros.nodes.actuator import ActuatorNode  # noqa: E402
from hop_ros.interfaces import (ACTIVATION_STAMPED_QOS, ACTIVATION_STAMPED_TOPIC,  # noqa: E402
                                RESET_SERVICE)
from hop_ros.nodes.common import profile, stamp_ns  # noqa: E402
from hop_ros.nodes.simulator import SimulatorNode  # noqa: E402
from hop_ros.suite.config import lead_steps  # noqa: E402

TS = 1e-3
N_HOPS = 12


def run_composed(tools, context, fl, fv, pattern, release=1.1, n_hops=N_HOPS, reset_after=None,
                 reset_height=None, lead=1, stamped=None):
    """One lockstep run in this process; returns (apex heights, observer, simulator).
    ``stamped``: a list that receives every (stamp, activation) the pattern node sends."""
    WAIT, spin_until = tools.WAIT, tools.spin_until
    sim = SimulatorNode(context=context, parameter_overrides=[
        Parameter('release_height', value=release), Parameter('max_hops', value=n_hops),
        Parameter('wait_for_nodes', value=['actuator', 'activation_pattern'])])
    act = ActuatorNode(context=context, parameter_overrides=[
        Parameter('fl_model', value=fl), Parameter('fv_model', value=fv)])
    pat = ActivationPatternNode(context=context, parameter_overrides=[
        Parameter('pattern_file', value=str(pattern)), Parameter('lead_steps', value=lead)])
    obs = tools.Observer(context)
    if stamped is not None:
        obs.create_subscription(
            JointState, ACTIVATION_STAMPED_TOPIC,
            lambda m: stamped.append((stamp_ns(m.header.stamp), m.position[0])),
            profile(ACTIVATION_STAMPED_QOS))
    executor = EventsExecutor(context=context)
    nodes = (sim, act, pat, obs)
    for node in nodes:
        executor.add_node(node)
    try:
        if reset_after is not None:
            client = obs.create_client(Trigger, RESET_SERVICE)
            assert spin_until(executor, lambda: sim.apex_count >= reset_after or sim.phase == 'finished')
            sim.set_parameters([Parameter('release_height', value=reset_height)])
            future = client.call_async(Trigger.Request())
            assert spin_until(executor, future.done)
            assert future.result().success, future.result().message
            assert f'{reset_height:g} m' in future.result().message
        executor.spin_until_future_complete(sim.done, timeout_sec=WAIT)
        assert sim.phase == 'finished', f'run did not finish within {WAIT} s (step {sim.step})'
        # The last events are in flight to the observer still.
        spin_until(executor, lambda: len(obs.apexes) >= n_hops
                   and sum(e[0] == 'apex' for e in obs.events) >= n_hops
                   and (stamped is None or _lead_received(obs, stamped, lead)), timeout=5.0)
        return np.array([h for _, h in sim.apexes]), obs, sim
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def _lead_received(obs, stamped, lead: int) -> bool:
    """The value for the step ``lead`` after the last state has arrived."""
    return bool(obs.states and stamped) and \
        max(ns for ns, _ in stamped) >= max(ns for ns, *_ in obs.states) + lead * round(TS * 1e9)


def test_multiprocess_lockstep_equals_sampled_mode(tools, node_proc, spawn, observer,
                                                   pattern_file):
    """Three node processes with their config files; every apex equals the core's sampled mode."""
    spin_until, wait_exit = tools.spin_until, tools.wait_exit
    obs, executor = observer
    pattern = pattern_file('hill', 'hill')
    act = node_proc('actuator', '-p', 'activation_source:=stamped')
    pat = node_proc('activation_pattern', '-p', f'pattern_file:={pattern}')
    # The forces are checked below: this listener has matched the actuator before a step.
    assert spin_until(executor, lambda: obs.force_sub.get_publisher_count() >= 1
                      or act.poll() is not None)
    sim = node_proc('simulator', '-p', 'release_height:=1.1', '-p', f'max_hops:={N_HOPS}',
                    '-p', 'wait_for_nodes:=[actuator, activation_pattern]')
    assert spin_until(executor, lambda: len(obs.apexes) >= N_HOPS or sim.poll() is not None)
    assert spin_until(executor, lambda: len(obs.apexes) >= N_HOPS
                      and len(obs.events) >= N_HOPS + 1, timeout=5.0)
    assert wait_exit(sim) == 0
    assert act.poll() is None and pat.poll() is None

    live = np.array(obs.apexes)
    sampled, _ = sampled_hops('hill', 'hill', pattern_file_genes(pattern), 1.1, N_HOPS, TS)
    assert live.shape == sampled.shape == (N_HOPS,)
    assert np.max(np.abs(live - sampled)) <= 1e-6, (live, sampled)

    # The events tell the same story: one 'release' at t = 0, then apexes at increasing times.
    # States are stamped k * Ts_ns exactly. (A passive listener slower than the loop may miss
    # states, KEEP_LAST; the loop itself cannot, and the apex equality above is the proof.)
    assert obs.events[0][:2] == ('release', 1.1) and obs.events[0][2] == 0
    assert [e[0] for e in obs.events[1:]] == ['apex'] * N_HOPS
    assert all(b[2] > a[2] for a, b in zip(obs.events, obs.events[1:]))
    assert obs.states and all(s[0] % 1_000_000 == 0 for s in obs.states)

    # The activation used for each step (muscle/force.position) is A(t_k - t_apex) of the
    # pattern, t_apex from the announced apexes: the stamped look-ahead never fell back.
    from hop_ros.model.activation import activation_at
    genes = pattern_file_genes(pattern)
    apex_times = [e[2] / 1e9 for e in obs.events]           # release (0) and the apexes
    assert len(obs.forces) > 1000
    for ns, used, _ in obs.forces:
        t = ns / 1e9
        t_apex = max(ta for ta in apex_times if ta <= t)
        assert abs(used - activation_at(genes, 0.025, t - t_apex)) < 1e-6, (t, used)
    assert 'no muscle/activation_stamped' not in spawn.output(act)

    # Against the continuous model the first hop is higher by the sampling effect (docs/model.md,
    # "Sampling matters"): +0.66 mm for this ramp at 1 kHz (+0.63 mm for the committed GA
    # pattern from its fixed point), first order in Ts (0.33 mm at 2 kHz, 0.065 mm at 10 kHz).
    continuous = simulate_cycles('hill', 'hill', pattern_file_genes(pattern), 1.1).y1[0]
    assert 3e-4 < live[0] - continuous < 1.5e-3


def pattern_file_genes(path):
    from hop_ros.model.activation import load_pattern
    return load_pattern(path).genes


def test_lockstep_is_deterministic(tools, ros_context, pattern_file):
    """Two runs with the same inputs: identical apex sequences (bit for bit, not just close)."""
    pattern = pattern_file('hill', 'hill')
    first, obs1, _ = run_composed(tools, ros_context, 'hill', 'hill', pattern)
    second, obs2, _ = run_composed(tools, ros_context, 'hill', 'hill', pattern)
    assert first.shape == (N_HOPS,)
    assert np.array_equal(first, second)
    assert obs1.apexes == obs2.apexes
    # The forces answered per step are the same too (the activation used for every step).
    assert obs1.forces == obs2.forces


def test_a_lead_sends_values_ahead_and_changes_no_hop(tools, ros_context, pattern_file):
    """The lead the suite uses in realtime: the values up to N steps ahead of the latest state
    go out, each apex is predicted before the values after it do (nothing is sent twice), and
    the value sent for every step is the lead-1 value, so the hops are the same bit for bit."""
    lead = lead_steps(TS)
    assert lead > 1
    pattern = pattern_file('hill', 'hill')
    exact: list[tuple[int, float]] = []
    ahead: list[tuple[int, float]] = []
    first, _, _ = run_composed(tools, ros_context, 'hill', 'hill', pattern, stamped=exact)
    second, obs, sim = run_composed(tools, ros_context, 'hill', 'hill', pattern, lead=lead,
                                    stamped=ahead)
    assert np.array_equal(first, second)
    last_state = max(ns for ns, *_ in obs.states)
    ts_ns = round(TS * 1e9)
    assert max(ns for ns, _ in ahead) == last_state + lead * ts_ns
    sent_twice = [ns for ns, n in collections.Counter(ns for ns, _ in ahead).items() if n > 1]
    assert sent_twice == []
    final = dict(ahead)
    assert all(final[ns] == a for ns, a in dict(exact).items())


def test_fv_constant_full_activation_composed(tools, ros_context, pattern_file):
    """A = 1: M[constant,constant] keeps its apex exactly; M[hill,constant] equals the sampled
    mode (whose held force gains a little energy per hop, where the continuous model keeps the
    apex: that drift is the sampling effect, not the loop)."""
    ones = np.ones(32)
    apexes, obs, _ = run_composed(tools, ros_context, 'constant', 'constant',
                                  pattern_file('constant', 'constant', ones), release=1.1)
    assert apexes.shape == (N_HOPS,)
    assert np.max(np.abs(apexes - 1.1)) < 1e-9
    assert all(a == 1.0 for _, a, _ in obs.forces)

    apexes, _, _ = run_composed(tools, ros_context, 'hill', 'constant',
                                pattern_file('hill', 'constant', ones), release=1.1)
    sampled, _ = sampled_hops('hill', 'constant', ones, 1.1, N_HOPS, TS)
    assert np.max(np.abs(apexes - sampled)) <= 1e-6
    continuous = simulate_cycles('hill', 'constant', ones, 1.1).y1[0]
    assert abs(continuous - 1.1) < 1e-9


def test_reset_drops_from_new_height(tools, ros_context, pattern_file):
    """hopper/reset after 3 hops drops from the new release_height; the hops after it equal the
    sampled mode from that height (the sample grid runs on; float noise only)."""
    pattern = pattern_file('hill', 'hill')
    apexes, obs, sim = run_composed(tools, ros_context, 'hill', 'hill', pattern, n_hops=8,
                                    reset_after=3, reset_height=1.15)
    releases = [e for e in obs.events if e[0] == 'release']
    assert [r[1] for r in releases] == [1.1, 1.15]
    assert releases[1][2] % 1_000_000 == 0 and releases[1][2] > 0
    # Apexes announced after the second release, against the core from 1.15 m.
    after = [e[1] for e in obs.events if e[0] == 'apex' and e[2] > releases[1][2]]
    sampled, _ = sampled_hops('hill', 'hill', pattern_file_genes(pattern), 1.15, len(after), TS)
    assert len(after) >= 4
    assert np.max(np.abs(np.array(after) - sampled)) <= 1e-6
