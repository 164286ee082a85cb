"""``hop-ros suite``: the four nodes of the hopping loop, started by script, and a summary.

One command starts the simulator, actuator, activation_pattern and analysis nodes, each as its
own OS process the way ``ros2 run`` would (``ros2 run`` itself when a ``ros2`` executable is on
PATH and hop_ros is in the ament index, else ``python -m hop_ros.nodes.<node>`` with the same
arguments), or, with ``--composed``, all four in one process on one executor. It waits until the
requested number of apexes was analysed, stops every process with SIGINT (escalating only if a
process does not exit), and writes a JSON summary.

The runner itself is a small rclpy client in its own process: it observes ``hopper/apex_event``,
``analysis/pairs`` and ``analysis/return_map``, and drives the perturbation schedule: every K
natural apexes it sets the simulator's ``release_height`` to the current fixed-point estimate
± δ (alternating) through the simulator's parameter service and calls ``hopper/reset``, so the
analysis node sees small perturbations around the fixed point to estimate S from (the paper
defines S as the slope at the fixed point).

Ctrl-C (SIGINT) or SIGTERM on the runner stops every child cleanly and still writes what it has.
Exit status: 0 done, 1 a node failed or the run timed out, 2 bad input, 130 interrupted.

Run standalone as ``python -m hop_ros.suite ...``; ``hop_ros.cli`` adds it as ``hop-ros suite``
through :func:`register`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hop_ros import rosenv
from hop_ros.interfaces import (COMPRESSIONS, EVENT_TOPIC, EXECUTORS, LOOP_NODES, MODES, PAIRS_TOPIC,
                                RESET_SERVICE, RETURN_MAP_FIELDS, RETURN_MAP_TOPIC, STATE_TOPIC,
                                SUITE_RUNNER)

NODES = LOOP_NODES
# Start order: the listeners first, the simulator (which starts the clock) last, so the initial
# release is heard by the analysis node.
START_ORDER = ('analysis', 'actuator', 'activation_pattern', 'simulator')
# Stop order: the simulator first (no new steps), the analysis node last (it closes the bag).
STOP_ORDER = ('simulator', 'activation_pattern', 'actuator', 'analysis')
LAWS = ('constant', 'linear', 'hill')
RELEASE_RANGE = (1.0, 1.5)        # [m], what a pattern file / the simulator accept
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
CONTAINER_FLAG = '--composed-container'
APEX_EVENT_TOPIC = EVENT_TOPIC
RUNNER_NODE = SUITE_RUNNER


class UsageError(Exception):
    """A user error: printed as one line, exit status 2."""


# --- command line ------------------------------------------------------------------------------

def _ranged(kind, lo=None, hi=None, lo_open=False, what=''):
    """An argparse type: ``kind`` in [lo, hi] (or (lo, hi] with lo_open), one-line errors."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f'{text!r}: expected {"an integer" if kind is int else "a number"}'
                f'{" " + what if what else ""}') from None
        if isinstance(value, float) and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f'{text!r}: expected a finite number')
        low_bad = lo is not None and (value <= lo if lo_open else value < lo)
        if low_bad or (hi is not None and value > hi):
            left = '(' if lo_open else '['
            raise argparse.ArgumentTypeError(
                f'{text!r}: expected a value in {left}{lo}, {"inf" if hi is None else hi}]'
                f'{" " + what if what else ""}')
        return value
    return parse


def _node_param(text: str) -> tuple[str, str, Any]:
    """``NODE.NAME=VALUE`` (VALUE parsed as YAML, like ``-p NAME:=VALUE``)."""
    import yaml

    head, sep, value = text.partition('=')
    node, dot, name = head.partition('.')
    if not sep or not dot or not name or node not in NODES:
        raise argparse.ArgumentTypeError(
            f'{text!r}: expected NODE.NAME=VALUE with NODE one of {", ".join(NODES)}')
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        parsed = value
    return node, name, parsed


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument('--fl', choices=LAWS, default='hill', help='force-length law (hill)')
    parser.add_argument('--fv', choices=LAWS, default='hill', help='force-velocity law (hill)')
    parser.add_argument('--hops', type=_ranged(int, 1, 100000), default=20,
                        help='natural apexes to analyse before stopping (20)')
    parser.add_argument('--release-height', type=_ranged(float, *RELEASE_RANGE, what='m'),
                        help="initial drop height [m] (default: the pattern's release_height)")
    parser.add_argument('--pattern', type=Path,
                        help='activation pattern file (default: config/patterns/<fl>_<fv>.yaml)')
    parser.add_argument('--perturb-every', type=_ranged(int, 0, 100000), default=4,
                        metavar='K', help='drop from the fixed-point estimate ± δ every K natural '
                        'apexes (4; 0 = never)')
    parser.add_argument('--perturb-size', type=_ranged(float, 0.0, 0.1, lo_open=True, what='m'),
                        default=0.005, metavar='DELTA', help='δ [m] (0.005)')
    parser.add_argument('--min-pairs', type=_ranged(int, 1, 100000), default=4,
                        help='perturbed pairs before the analysis publishes S (4)')
    parser.add_argument('--fit-halfwidth', type=_ranged(float, 0.0, 0.5, what='m'),
                        help='fit only pairs within this of yfix [m] (default 2 δ; 0 = all): '
                        'S is the local slope, and the map is curved')
    parser.add_argument('--control-period', type=_ranged(float, 0.0, 0.1, lo_open=True,
                                                         what='s'),
                        default=0.001, help='simulator control period Ts [s] (0.001 = 1 kHz)')
    parser.add_argument('--mode', choices=MODES, default='lockstep',
                        help='simulator stepping (lockstep)')
    parser.add_argument('--record', type=Path, metavar='DIR',
                        help='record hopper/apex and hopper/apex_event into this bag directory')
    parser.add_argument('--compression', choices=COMPRESSIONS, default='zstd',
                        help='bag chunk compression (zstd)')
    parser.add_argument('--summary-json', type=Path, metavar='FILE',
                        help='write the run summary here (JSON)')
    parser.add_argument('--composed', action='store_true',
                        help='run the four nodes in one process on one executor')
    parser.add_argument('--executor', choices=EXECUTORS, default='events',
                        help='executor of every node process, or of the --composed one '
                        '(events = rclpy.experimental.EventsExecutor, single = '
                        'SingleThreadedExecutor)')
    parser.add_argument('--domain-id', type=_ranged(int, 0, 232),
                        help='ROS_DOMAIN_ID of the run (default: $ROS_DOMAIN_ID, else a random '
                        'id)')
    parser.add_argument('--timeout', type=_ranged(float, 0.0, None, lo_open=True, what='s'),
                        help='wall-time bound of the run [s] (default 60 + 2 s per hop)')
    parser.add_argument('--log-dir', type=Path,
                        help="write each node's output to DIR/<node>.log instead of the terminal")
    parser.add_argument('-p', '--param', dest='params', type=_node_param, action='append',
                        default=[], metavar='NODE.NAME=VALUE',
                        help='extra node parameter (repeatable), e.g. simulator.step_timeout=2.0')
    parser.add_argument('-q', '--quiet', action='store_true', help='no progress lines')
    return parser


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``suite`` subcommand to an argparse subparsers object (used by hop_ros.cli)."""
    parser = subparsers.add_parser(
        'suite', help='run the hopping loop (four nodes) and summarise the return map',
        description=__doc__.split('\n\n')[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(parser)
    parser.set_defaults(func=run_from_args)
    return parser


def build_parser(prog: str = 'hop-ros suite') -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split('\n\n')[1])
    return add_arguments(parser)


# --- configuration -----------------------------------------------------------------------------

@dataclass
class SuiteConfig:
    """Everything a run needs, validated; node parameters per node."""

    fl: str
    fv: str
    hops: int
    pattern_file: Path
    release_height: float
    perturb_every: int
    perturb_size: float
    composed: bool
    executor: str
    timeout: float
    domain_id: int | None
    record: Path | None
    summary_json: Path | None
    log_dir: Path | None
    quiet: bool
    node_params: dict[str, dict[str, Any]] = field(default_factory=dict)


def make_config(args: argparse.Namespace) -> SuiteConfig:
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.errors import ModelInputError
    from hop_ros.paths import pattern_path

    pattern_file = args.pattern or pattern_path(args.fl, args.fv)
    if args.pattern is None and not pattern_file.is_file():
        raise UsageError(f'no committed pattern for M[{args.fl},{args.fv}] at {pattern_file}: '
                         f'expected a pattern file (pass --pattern FILE)')
    try:
        pattern = load_pattern(pattern_file)
    except ModelInputError as exc:
        raise UsageError(str(exc)) from None
    if (pattern.fl, pattern.fv) != (args.fl, args.fv):
        raise UsageError(f'{pattern_file}: pattern is for M[{pattern.fl},{pattern.fv}], '
                         f'expected M[{args.fl},{args.fv}] (or pass --fl/--fv to match)')
    release = args.release_height if args.release_height is not None else pattern.release_height
    if args.summary_json is not None:
        # Checked before the run, so a long run never ends without its summary.
        parent = args.summary_json.resolve().parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f'--summary-json {args.summary_json}: cannot create {parent} '
                             f'({exc.strerror or exc})') from None
        if not os.access(parent, os.W_OK):
            raise UsageError(f'--summary-json {args.summary_json}: {parent} is not writable')
    if args.record is not None and args.record.exists() and (
            not args.record.is_dir() or any(args.record.iterdir())):
        raise UsageError(f'--record {args.record}: already exists and is not an empty directory '
                         f'(expected a new bag name)')
    if args.summary_json is not None and args.summary_json.is_dir():
        raise UsageError(f'--summary-json {args.summary_json}: is a directory, expected a file')
    timeout = args.timeout if args.timeout is not None else 60.0 + 2.0 * args.hops
    node_params: dict[str, dict[str, Any]] = {
        'simulator': {'release_height': float(release),
                      'control_period': float(args.control_period), 'mode': args.mode,
                      # Start stepping once the actuator, activation_pattern and the
                      # runner listen (see RunObserver: the start gate), and, by name (a
                      # recorder would count too), once the analysis node listens as well.
                      'min_subscribers': 3,
                      'start_after_nodes': ['analysis', 'actuator', 'activation_pattern',
                                            RUNNER_NODE]},
        'actuator': {'fl_model': args.fl, 'fv_model': args.fv},
        'activation_pattern': {'pattern_file': str(Path(pattern_file).resolve()),
                               'fl_model': args.fl, 'fv_model': args.fv},
        'analysis': {'output': str(args.record.resolve()) if args.record else '',
                     'compression': args.compression, 'min_pairs': int(args.min_pairs),
                     'fit_halfwidth': float(2.0 * args.perturb_size
                                            if args.fit_halfwidth is None
                                            else args.fit_halfwidth)},
    }
    for node, name, value in args.params:
        node_params[node][name] = value
    # `-p simulator.release_height=...` wins over --release-height, for the runner's own
    # re-drops and offline reference too.
    release = node_params['simulator']['release_height']
    return SuiteConfig(fl=args.fl, fv=args.fv, hops=args.hops,
                       pattern_file=Path(pattern_file).resolve(), release_height=float(release),
                       perturb_every=args.perturb_every, perturb_size=args.perturb_size,
                       composed=args.composed, executor=args.executor, timeout=timeout,
                       domain_id=args.domain_id,
                       record=args.record.resolve() if args.record else None,
                       summary_json=args.summary_json, log_dir=args.log_dir, quiet=args.quiet,
                       node_params=node_params)


def write_params_file(path: Path, params: dict[str, Any]) -> Path:
    """A ROS params file for one node process (``/**`` matches the one node it holds)."""
    import yaml

    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}, sort_keys=False),
                    encoding='utf-8')
    return path


# --- processes ---------------------------------------------------------------------------------

def ros2_run_available() -> bool:
    """True when ``ros2 run hop_ros <node>`` would work here."""
    if shutil.which('ros2') is None:
        return False
    try:
        from ament_index_python.packages import get_package_prefix
        get_package_prefix('hop_ros')
    except Exception:  # noqa: BLE001 - not in the index, or no ament_index at all
        return False
    return True


def child_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` plus, when hop_ros is not installed, the checkout on PYTHONPATH."""
    import importlib.util

    env = dict(env)
    root = str(Path(__file__).resolve().parents[1])
    spec = importlib.util.find_spec('hop_ros')
    site = {str(Path(p).resolve()) for p in sys.path if p and 'site-packages' in p}
    origin = str(Path(spec.origin).resolve().parents[1]) if spec and spec.origin else root
    if origin not in site:
        parts = [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
        if origin not in parts:
            env['PYTHONPATH'] = os.pathsep.join([origin] + parts)
    return env


def node_cmd(node: str, params_file: Path, use_ros2: bool, executor: str) -> list[str]:
    # Every node's main() takes `--executor events|single` besides the ROS arguments.
    args = ['--executor', executor, '--ros-args', '--params-file', str(params_file)]
    if use_ros2:
        return ['ros2', 'run', 'hop_ros', node, *args]
    return rosenv.node_command(f'hop_ros.nodes.{node}', args)


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log: Path | None


class Children:
    """The processes of one run; always stopped with SIGINT first, in STOP_ORDER."""

    def __init__(self, env: dict[str, str], log_dir: Path | None) -> None:
        self.env = env
        self.log_dir = log_dir
        self.children: list[Child] = []

    def start(self, name: str, cmd: list[str]) -> Child:
        log = None
        kwargs: dict[str, Any] = {}
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = self.log_dir / f'{name}.log'
            fh = open(log, 'wb')
            kwargs = {'stdout': fh, 'stderr': subprocess.STDOUT}
        try:
            proc = rosenv.start(cmd, self.env, stdin=subprocess.DEVNULL, **kwargs)
        finally:
            if kwargs:
                kwargs['stdout'].close()
        child = Child(name, proc, log)
        self.children.append(child)
        return child

    def failed(self) -> Child | None:
        for child in self.children:
            if child.proc.poll() is not None:
                return child
        return None

    def stop_all(self) -> dict[str, int | None]:
        order = {name: i for i, name in enumerate(STOP_ORDER + ('composed',))}
        codes: dict[str, int | None] = {}
        for child in sorted(self.children, key=lambda c: order.get(c.name, 0)):
            codes[child.name] = rosenv.stop(child.proc)
        return codes


# --- the runner's ROS client -------------------------------------------------------------------

class RunObserver:
    """The runner's node: watches events, pairs and the estimate; perturbs the simulator."""

    def __init__(self, context, cfg: SuiteConfig, log) -> None:
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        import rclpy

        self.cfg = cfg
        self.log = log
        self.node = rclpy.create_node(RUNNER_NODE, context=context,
                                      start_parameter_services=False)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointState, APEX_EVENT_TOPIC, self._on_event, qos)
        self.node.create_subscription(Float64MultiArray, PAIRS_TOPIC, self._on_pair, qos)
        self.node.create_subscription(Float64MultiArray, RETURN_MAP_TOPIC, self._on_map, qos)
        # The start gate: the simulator starts stepping once hopper/state has min_subscribers
        # (3) matched subscriptions: actuator, activation_pattern and this one. Matching ours
        # means the simulator's publishers are matched to this process, so the initial release
        # is heard; the gate is dropped at the first event (no 1 kHz stream through here).
        self._gate = self.node.create_subscription(
            JointState, STATE_TOPIC, lambda _msg: None,
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                       reliability=ReliabilityPolicy.BEST_EFFORT))
        self.params = AsyncParameterClient(self.node, 'simulator')
        self.reset = self.node.create_client(Trigger, RESET_SERVICE)
        self._trigger = Trigger
        self.events: list[tuple[str, float, float, float]] = []  # kind, height, sim t, wall t
        self.pairs: list[list[float]] = []
        self.estimate: list[float] | None = None
        self.estimate_after_pairs = -1
        self.apexes_in_chain = 0
        self.releases = 0
        self.pending: str | None = None   # why no new perturbation may start now
        self.sign = 1.0
        self.perturbations: list[dict[str, Any]] = []
        self.redrops: list[dict[str, Any]] = []
        self.errors: list[str] = []

    # subscriptions
    def _on_event(self, msg) -> None:
        kind = msg.name[0] if len(msg.name) else '?'
        height = float(msg.position[0]) if len(msg.position) else math.nan
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.events.append((kind, height, t, time.monotonic()))
        if len(self.events) == 1:
            self.node.destroy_subscription(self._gate)
            if kind != 'release':
                self.redrop()
        if kind == 'release':
            self.releases += 1
            self.apexes_in_chain = 0
            if self.pending == 'released':
                self.pending = None
        elif kind == 'apex':
            self.apexes_in_chain += 1
            self.maybe_perturb()

    def _on_pair(self, msg) -> None:
        self.pairs.append([float(v) for v in msg.data])
        if not self.cfg.quiet and len(self.pairs) % 10 == 0:
            self.log(f'{len(self.pairs)}/{self.cfg.hops} apexes analysed')

    def _on_map(self, msg) -> None:
        self.estimate = [float(v) for v in msg.data]
        self.estimate_after_pairs = len(self.pairs)

    # perturbation schedule
    def fixed_point_estimate(self) -> float | None:
        if self.estimate is not None and math.isfinite(self.estimate[2]):
            return self.estimate[2]
        apexes = [e[1] for e in self.events if e[0] == 'apex']
        return apexes[-1] if apexes else None

    def maybe_perturb(self) -> None:
        from rclpy.parameter import Parameter

        k = self.cfg.perturb_every
        if (k <= 0 or self.pending is not None or self.apexes_in_chain < k
                or len(self.pairs) >= self.cfg.hops):
            return
        yfix = self.fixed_point_estimate()
        if yfix is None or not self.params.services_are_ready() \
                or not self.reset.service_is_ready():
            return
        lo, hi = RELEASE_RANGE
        target = min(max(yfix + self.sign * self.cfg.perturb_size, lo + 1e-6), hi)
        self.sign = -self.sign
        self.pending = 'setting'
        record = {'release_height': target, 'after_apexes': len(self.pairs), 'ok': False,
                  'releases_before': self.releases}
        self.perturbations.append(record)
        future = self.params.set_parameters([Parameter('release_height', value=target)])
        future.add_done_callback(lambda f: self._on_param_set(f, record))

    def redrop(self) -> None:
        """Drop again from the initial height: the run's first release was not heard.

        The simulator starts stepping once the actuator and activation_pattern listen; the
        analysis node (and we) may match its event publisher a moment later and miss the
        initial release. Dropping again once events do arrive makes the first chain complete
        (and the bag hold it).
        """
        if self.pending is not None or not self.reset.service_is_ready():
            return
        self.pending = 'resetting'
        record = {'release_height': self.cfg.release_height, 'after_apexes': len(self.pairs),
                  'ok': False, 'releases_before': self.releases, 'initial': True}
        self.redrops.append(record)
        self.reset.call_async(self._trigger.Request()).add_done_callback(
            lambda f: self._on_reset(f, record))

    def _fail_perturbation(self, text: str) -> None:
        self.errors.append(text)
        self.log(text)
        self.pending = None
        self.apexes_in_chain = 0

    def _on_param_set(self, future, record) -> None:
        response = future.result()
        results = list(getattr(response, 'results', []) or [])
        if not results or not results[0].successful:
            reason = results[0].reason if results else 'no answer'
            self._fail_perturbation(f'simulator refused release_height='
                                    f'{record["release_height"]:.6f}: {reason}')
            return
        self.pending = 'resetting'
        self.reset.call_async(self._trigger.Request()).add_done_callback(
            lambda f: self._on_reset(f, record))

    def _on_reset(self, future, record) -> None:
        response = future.result()
        if response is None or not response.success:
            self._fail_perturbation(f'hopper/reset failed: '
                                    f'{getattr(response, "message", "no answer")}')
            return
        record['ok'] = True
        # The next perturbation counts apexes from the release this reset causes; its event
        # may arrive before or after this answer.
        self.pending = None if self.releases > record['releases_before'] else 'released'

    # results
    def done(self) -> bool:
        if len(self.pairs) < self.cfg.hops:
            return False
        # The estimate that follows the last counted pair (same callback in the analysis node).
        return self.estimate_after_pairs >= self.cfg.hops

    def timing(self) -> dict[str, float]:
        """Sim time over the wall time of the stepping, from the apex events' stamps."""
        if len(self.events) < 2:
            return {'sim_time': math.nan, 'stepping_wall_time': math.nan,
                    'real_time_factor': math.nan}
        sim = 0.0
        for a, b in zip(self.events[:-1], self.events[1:]):
            if b[2] > a[2]:   # a clock that restarted adds nothing
                sim += b[2] - a[2]
        wall = self.events[-1][3] - self.events[0][3]
        return {'sim_time': sim, 'stepping_wall_time': wall,
                'real_time_factor': sim / wall if wall > 0 else math.nan}


# --- the run -----------------------------------------------------------------------------------

class _Stop:
    """Ctrl-C / SIGTERM: set a flag; the main loop stops the children and writes the summary."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Stop:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, _frame) -> None:
        self.signal = signum

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


def _log_to_stderr(text: str) -> None:
    print(f'[suite] {text}', file=sys.stderr, flush=True)


def run(cfg: SuiteConfig, log=_log_to_stderr) -> tuple[int, dict[str, Any]]:
    """Run the suite; returns (exit status, summary)."""
    if cfg.domain_id is not None:
        # --domain-id wins over an inherited ROS_DOMAIN_ID (for us and every child).
        os.environ['ROS_DOMAIN_ID'] = str(cfg.domain_id)
    rosenv.apply_ros_defaults()
    env = child_env(rosenv.ros_env())
    t_start = time.monotonic()
    summary: dict[str, Any] = {
        'model': {'fl': cfg.fl, 'fv': cfg.fv}, 'pattern_file': str(cfg.pattern_file),
        'hops_requested': cfg.hops, 'composed': cfg.composed,
        'executor': cfg.executor,
        'domain_id': int(env['ROS_DOMAIN_ID']),
        'parameters': cfg.node_params,
        'perturbation': {'every': cfg.perturb_every, 'size': cfg.perturb_size},
        'bag': str(cfg.record) if cfg.record else None,
    }
    use_ros2 = ros2_run_available() and not cfg.composed
    summary['launcher'] = ('composed' if cfg.composed
                           else 'ros2 run' if use_ros2 else 'python -m')
    status, reason = EXIT_FAILED, 'not started'

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = rclpy.Context()
    # Our own signal handling: Ctrl-C must stop the children, not just our context.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    children = Children(env, cfg.log_dir)
    observer = None
    workdir = Path(tempfile.mkdtemp(prefix='hop_suite_'))
    with _Stop() as stop:
        try:
            observer = RunObserver(context, cfg, log)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(observer.node)
            deadline = t_start + cfg.timeout
            if not cfg.quiet:
                log(f'M[{cfg.fl},{cfg.fv}], {cfg.hops} apexes, domain {env["ROS_DOMAIN_ID"]}, '
                    f'{summary["launcher"]}')
            status, reason = _start_nodes(cfg, children, observer, executor, workdir, use_ros2,
                                          stop, deadline)
            if status == EXIT_OK:
                status, reason = _wait_done(cfg, children, observer, executor, stop, deadline)
        finally:
            summary['pids'] = {c.name: c.proc.pid for c in children.children}
            codes = children.stop_all()
            summary['exit_codes'] = codes
            if observer is not None:
                _fill_results(summary, observer)
                observer.node.destroy_node()
            if context.ok():
                rclpy.shutdown(context=context)
            shutil.rmtree(workdir, ignore_errors=True)
    summary['status'] = reason
    summary['wall_time'] = time.monotonic() - t_start
    return status, summary


def _start_nodes(cfg, children, observer, executor, workdir, use_ros2, stop, deadline):
    def wait(predicate, what):
        while not predicate():
            if stop.signal is not None:
                return EXIT_INTERRUPTED, 'interrupted'
            failed = children.failed()
            if failed is not None:
                return EXIT_FAILED, (f'node {failed.name} exited with status '
                                     f'{failed.proc.returncode} during start-up')
            if time.monotonic() > deadline:
                return EXIT_FAILED, f'timeout while waiting for {what}'
            executor.spin_once(timeout_sec=0.05)
        return EXIT_OK, 'started'

    node = observer.node
    if cfg.composed:
        spec = workdir / 'composed.json'
        spec.write_text(json.dumps({'params': cfg.node_params, 'executor': cfg.executor}),
                        encoding='utf-8')
        children.start('composed', [sys.executable, '-m', 'hop_ros.suite', CONTAINER_FLAG,
                                    str(spec)])
        return wait(lambda: observer.reset.service_is_ready()
                    and _has_subscriber(node, APEX_EVENT_TOPIC, 'analysis'), 'the nodes')
    for name in START_ORDER:
        params_file = write_params_file(workdir / f'{name}.yaml', cfg.node_params[name])
        children.start(name, node_cmd(name, params_file, use_ros2, cfg.executor))
        if name == 'activation_pattern':
            # Everything that listens is up before the simulator starts the clock.
            code, why = wait(lambda: _has_subscriber(node, APEX_EVENT_TOPIC, 'analysis')
                             and {'actuator', 'activation_pattern'} <= set(node.get_node_names()),
                             'analysis, actuator and activation_pattern')
            if code != EXIT_OK:
                return code, why
    return wait(observer.reset.service_is_ready, 'the simulator')


def _has_subscriber(node, topic: str, node_name: str) -> bool:
    return any(info.node_name == node_name for info in node.get_subscriptions_info_by_topic(topic))


def _wait_done(cfg, children, observer, executor, stop, deadline):
    grace_until = None
    while True:
        if stop.signal is not None:
            return EXIT_INTERRUPTED, 'interrupted'
        if observer.done():
            return EXIT_OK, 'done'
        if len(observer.pairs) >= cfg.hops:
            # Enough apexes but no estimate after them (too few perturbed pairs): wait briefly
            # for a late return map, then finish with what there is.
            grace_until = grace_until or time.monotonic() + 1.0
            if time.monotonic() > grace_until:
                return EXIT_OK, 'done (no return-map estimate after the last apex)'
        failed = children.failed()
        if failed is not None:
            return EXIT_FAILED, f'node {failed.name} exited with status {failed.proc.returncode}'
        if time.monotonic() > deadline:
            return EXIT_FAILED, (f'timeout after {cfg.timeout:g} s with '
                                 f'{len(observer.pairs)}/{cfg.hops} apexes analysed')
        executor.spin_once(timeout_sec=0.05)


def _fill_results(summary: dict[str, Any], obs: RunObserver) -> None:
    est = dict(zip(RETURN_MAP_FIELDS, obs.estimate)) if obs.estimate else {}
    summary.update({
        'apex_heights': [e[1] for e in obs.events if e[0] == 'apex'],
        'releases': [e[1] for e in obs.events if e[0] == 'release'],
        'events': [{'kind': k, 'height': h, 'sim_time': t} for k, h, t, _ in obs.events],
        'pairs': obs.pairs,
        'apexes_analysed': len(obs.pairs),
        'fixed_point': est.get('yfix'),
        'S': est.get('S'),
        'S_stderr': est.get('S_stderr'),
        'return_map': est or None,
        'perturbations': obs.perturbations,
        'initial_redrop': obs.redrops,
        'errors': obs.errors,
    })
    summary.update(obs.timing())


def offline_reference(cfg: SuiteConfig) -> dict[str, Any]:
    """What the core computes offline for this run: the fixed point nearest the release height
    and S, for the sampled-control model (the live loop's physics) and the continuous one."""
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import nearest_fixed_point

    pattern = load_pattern(cfg.pattern_file)
    period = float(cfg.node_params['simulator']['control_period'])
    out: dict[str, Any] = {}
    for name, ts in (('sampled', period), ('continuous', None)):
        fp = nearest_fixed_point(cfg.fl, cfg.fv, pattern.genes, cfg.release_height,
                                 grid_step=pattern.grid_step, control_period=ts)
        out[name] = {'fixed_point': fp.y if fp else None, 'S': fp.S if fp else None}
    out['sampled']['control_period'] = period
    return out


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    from hop_ros.files import write_json

    write_json(path, summary)


def _print_summary(summary: dict[str, Any]) -> None:
    def f(x, fmt):
        return 'n/a' if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt % x

    print(f'M[{summary["model"]["fl"]},{summary["model"]["fv"]}]: {summary["status"]}; '
          f'{summary.get("apexes_analysed", 0)} apexes analysed; '
          f'yfix {f(summary.get("fixed_point"), "%.5f")} m, '
          f'S {f(summary.get("S"), "%.4f")} ± {f(summary.get("S_stderr"), "%.4f")}; '
          f'real-time factor {f(summary.get("real_time_factor"), "%.2f")}; '
          f'wall {f(summary.get("wall_time"), "%.1f")} s')
    for name, ref in (summary.get('offline') or {}).items():
        print(f'  offline {name:<10} model: yfix {f(ref.get("fixed_point"), "%.5f")} m, '
              f'S {f(ref.get("S"), "%.4f")}')


def run_from_args(args: argparse.Namespace) -> int:
    try:
        cfg = make_config(args)
    except UsageError as exc:
        print(f'hop-ros suite: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    status, summary = run(cfg)
    if summary.get('S') is not None:
        summary['offline'] = offline_reference(cfg)
    if not cfg.quiet:
        _print_summary(summary)
    if cfg.summary_json is not None:
        try:
            write_summary(cfg.summary_json, summary)
        except OSError as exc:
            # The run's results were printed above; say in one line why the file is missing.
            print(f'hop-ros suite: error: --summary-json {cfg.summary_json}: cannot write '
                  f'({exc.strerror or exc})', file=sys.stderr)
            return EXIT_USAGE
    if status == EXIT_FAILED:
        print(f'hop-ros suite: {summary["status"]}', file=sys.stderr)
    return status


# --- the composed process ----------------------------------------------------------------------

def container_main(spec_path: str) -> int:
    """All four nodes in this process, on one executor (started by the runner, --composed)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from hop_ros.nodes.activation_pattern import ActivationPatternNode
    from hop_ros.nodes.actuator import ActuatorNode
    from hop_ros.nodes.analysis import AnalysisNode
    from hop_ros.nodes.common import _one_line, make_executor, spin_until_stopped, user_errors
    from hop_ros.nodes.simulator import SimulatorNode

    spec = json.loads(Path(spec_path).read_text(encoding='utf-8'))
    classes = {'analysis': AnalysisNode, 'actuator': ActuatorNode,
               'activation_pattern': ActivationPatternNode, 'simulator': SimulatorNode}
    # Signals only complete the future spin_until_stopped spins on (see there for why).
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    nodes = []
    status = 0
    try:
        executor = make_executor('single' if spec.get('executor') == 'single' else 'events')
        for name in START_ORDER:
            overrides = [Parameter(k, value=v) for k, v in spec['params'][name].items()]
            node = classes[name](parameter_overrides=overrides)
            nodes.append(node)
            executor.add_node(node)
        spin_until_stopped(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except user_errors() as exc:
        print(f'composed: {_one_line(exc)}', file=sys.stderr)
        status = 2
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        # Reverse start order: the simulator stops stepping first, analysis closes its bag last.
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [CONTAINER_FLAG] and len(argv) == 2:
        return container_main(argv[1])
    args = build_parser('python -m hop_ros.suite').parse_args(argv)
    return run_from_args(args)


if __name__ == '__main__':
    sys.exit(main())
