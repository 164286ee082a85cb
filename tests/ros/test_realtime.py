"""Realtime start: the simulator steps only once an actuator has answered its probe state.

A realtime loop cannot wait for anything once it runs, so the start is where it waits: without an
answer to the state of step 0 it does not simulate at all, and a missing actuator is a clear
error instead of a mass falling through the ground.
"""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')
pytestmark = pytest.mark.serial      # realtime loops: never beside another worker's processes


def test_realtime_without_an_actuator_is_a_clear_error_not_a_fall(tools, node_proc, spawn,
                                                                 observer):
    obs, executor = observer
    sim = node_proc('simulator', '-p', 'mode:=realtime', '-p', 'start_timeout:=2.0',
                    '-p', 'release_height:=1.1')
    assert tools.spin_until(executor, lambda: sim.poll() is not None)
    assert sim.wait() == 1
    out = spawn.output(sim)
    errors = [line for line in out.splitlines() if 'ERROR' in line]
    assert len(errors) == 1 and 'no answer' in errors[0] and 'probe' in errors[0] \
        and 'actuator' in errors[0], out
    assert 'left the model' not in out and 'Traceback' not in out
    # Nothing was simulated: no state but the probe of step 0 (maybe re-sent), no apex. (How
    # many of those the observer caught before the simulator gave up is not the point.)
    assert all(s[0] == 0 for s in obs.states)
    assert all(e[0] == 'release' for e in obs.events)


def test_realtime_actuator_that_starts_late_still_gets_the_whole_run(tools, node_proc, spawn,
                                                                    observer):
    obs, executor = observer
    sim = node_proc('simulator', '-p', 'mode:=realtime', '-p', 'start_timeout:=60.0',
                    '-p', 'release_height:=1.1', '-p', 'max_hops:=3')
    assert tools.wait_output(spawn, sim, 'waiting for', executor=executor)
    assert tools.spin_until(executor, lambda: obs.states)
    node_proc('actuator', '-p', 'fl_model:=constant', '-p', 'fv_model:=constant',
              '-p', 'initial_activation:=1.0')
    assert tools.spin_until(executor, lambda: sim.poll() is not None)
    assert sim.wait() == 0, spawn.output(sim)
    assert [e[0] for e in obs.events] == ['release', 'apex', 'apex', 'apex']
    # Fv and Fl constant at full activation: the hops keep their height (held forces per ms
    # give a little energy, the sampling effect, never a fall).
    assert all(abs(e[1] - 1.1) < 0.01 for e in obs.events)
