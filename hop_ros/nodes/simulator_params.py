"""The simulator's parameters: declared with descriptors, checked together, as one settings object.

What they mean for the run is in msg_docs/ (the start gate, perturbations, realtime); the
mechanics come from the model parameters every node declares the same way
(:mod:`hop_ros.nodes.model_params`).
"""

from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import ParameterType

from hop_ros.interfaces import COMMAND_FORMS, MODES
from hop_ros.model.activation import RELEASE_RANGE
from hop_ros.model.params import Params
from hop_ros.nodes.command import command_topic
from hop_ros.nodes.common import (StartupError, declare_float, declare_int, declare_string,
                                  descriptor)
from hop_ros.nodes.model_params import declare_model_params

# Parameters that may change while the simulator runs (the others are read-only).
RUNTIME = ('release_height', 'step_timeout', 'max_wait', 'max_hops', 'max_sim_time',
           'perturb_every', 'perturb_size')


@dataclass
class SimulatorSettings:
    release_height: float
    ts_ns: int                # the control period in whole nanoseconds
    mode: str
    step_timeout: float
    start_timeout: float
    max_wait: float
    max_hops: int
    max_sim_time: float
    wait_for: list[str]
    perturb_every: int
    perturb_size: float
    command_form: str
    command_topic: str
    params: Params

    @property
    def ts(self) -> float:
        # Ts_ns / 1e9 is the double nearest to the period (0.001 for 1 ms), as the core uses.
        return self.ts_ns / 1e9

    def release_error(self, height: float) -> str | None:
        """Why ``height`` cannot be a release height (the descriptor's range cannot know L0:
        a drop from below it starts in stance), or None."""
        if height >= self.params.L0:
            return None
        return f'release_height={height!r}: expected >= L0 = {self.params.L0:g} m'

    def update(self, values: dict) -> None:
        for name in RUNTIME:
            if name in values:
                setattr(self, name, values[name])


def declare_simulator(node) -> SimulatorSettings:
    """Declare every simulator parameter on ``node``; StartupError names a bad value."""
    lo, hi = RELEASE_RANGE
    release = declare_float(
        node, 'release_height', 1.05, lo, hi,
        'Height [m] the mass is dropped from (v = 0) at start and by hopper/reset.')
    period = declare_float(
        node, 'control_period', 0.001, 1e-5, 0.1,
        'Control period Ts [s]: the muscle force is sampled and held over each period. '
        'Must be a whole number of nanoseconds.', read_only=True)
    mode = declare_string(
        node, 'mode', 'lockstep',
        'lockstep: each step waits for the answer to that step (deterministic); realtime: '
        'wall-clock paced, the last force held if an answer is late.',
        choices=MODES, read_only=True)
    step_timeout = declare_float(
        node, 'step_timeout', 1.0, 0.01, 3600.0,
        'Lockstep (and the start probe): seconds without an answer before a warning and a '
        're-send of the state.')
    start_timeout = declare_float(
        node, 'start_timeout', 0.0, 0.0, 3600.0,
        'Seconds to wait for the first answer (to the probe state of step 0) before ending '
        'with an error, exit status 1 (0 = wait as long as it takes).', read_only=True)
    max_wait = declare_float(
        node, 'max_wait', 0.0, 0.0, 1.0,
        'Realtime: how long past its deadline a step may wait for its own answer [s] before the '
        'last force is held instead (0 = hold at once: a plant that never waits). A step that '
        'waits is late, and the schedule slips by the wait.')
    max_hops = declare_int(node, 'max_hops', 0, 0, 1_000_000_000,
                           'End the run after this many apexes (0 = unlimited).')
    max_sim_time = declare_float(node, 'max_sim_time', 0.0, 0.0, 1e7,
                                 'End the run at this simulation time [s] (0 = unlimited).')
    wait_for = [n for n in node.declare_parameter('wait_for_nodes', [''], descriptor(
        'Step only once each of these nodes (by name) subscribes to hopper/state or '
        'hopper/apex_event; empty = wait only for an answer to the probe state.',
        ptype=ParameterType.PARAMETER_STRING_ARRAY)).value if n]
    every = declare_int(
        node, 'perturb_every', 0, 0, 1_000_000,
        'Every this many natural apexes, drop from the fixed-point estimate +- perturb_size '
        'at the next step (0 = never): what the live S is measured from.')
    size = declare_float(node, 'perturb_size', 0.005, 1e-6, 0.1,
                         'Size [m] of the alternating drops around the fixed point.')
    form = declare_string(
        node, 'command_form', COMMAND_FORMS[0],
        'How the force arrives: joint_state (stamped, on muscle/force) or '
        "float64_multi_array (ros2_control's forward command form).",
        choices=COMMAND_FORMS, read_only=True)
    topic = command_topic(form, declare_string(
        node, 'command_topic', '',
        "Topic of the force commands ('' = muscle/force, or effort_controller/commands for "
        'float64_multi_array).', read_only=True))
    params = declare_model_params(node, read_only=True)
    ts_ns = round(period * 1e9)
    if ts_ns <= 0 or abs(ts_ns - period * 1e9) > 1e-3:
        raise StartupError(f'control_period={period!r}: expected a whole number of '
                           f'nanoseconds in [1e-05, 0.1] s')
    settings = SimulatorSettings(release, ts_ns, mode, step_timeout, start_timeout, max_wait,
                                 max_hops, max_sim_time, wait_for, every, size, form, topic,
                                 params)
    error = settings.release_error(release)
    if error:
        raise StartupError(error)
    return settings
