"""``hop-ros suite``: arguments, the run, the printed result and the summary file."""

from __future__ import annotations

import argparse
import faulthandler
import math
import sys
from pathlib import Path
from typing import Any

from hop_ros.interfaces import COMPRESSIONS, EXECUTORS, LOOP_NODES, MAX_RUN_HOPS, MODES
from hop_ros.model.activation import RELEASE_RANGE
from hop_ros.model.muscle import LAWS
from hop_ros.model.trigger import TRIGGERS

# [s] past --timeout: the children's bounded stop (rosenv.stop_all: 5 + 3 + 3 s) and slack.
HANG_MARGIN = 30.0
TEARDOWN_BOUND = 10.0   # [s] for the runner's own node and context, once the run is reported

DESCRIPTION = ('Run the hopping loop -- simulator, actuator, activation_pattern and analysis, '
               "each its own process as `ros2 run` would start it (or all in one with "
               '--composed) -- perturb it around its fixed point, and summarise the live '
               'return map beside what the core computes offline.')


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
    from hop_ros import safe_yaml

    head, sep, value = text.partition('=')
    node, dot, name = head.partition('.')
    if not sep or not dot or not name or node not in LOOP_NODES:
        raise argparse.ArgumentTypeError(
            f'{text!r}: expected NODE.NAME=VALUE with NODE one of {", ".join(LOOP_NODES)}')
    try:
        parsed = safe_yaml.loads(value, source=text)
    except safe_yaml.YamlFileError:
        parsed = value
    return node, name, parsed


def _namespace(text: str) -> str:
    if text in ('', '/'):
        return ''
    name = text if text.startswith('/') else '/' + text
    parts = name[1:].split('/')
    if not all(p and (p[0].isalpha() or p[0] == '_') and all(c.isalnum() or c == '_' for c in p)
               for p in parts):
        raise argparse.ArgumentTypeError(f'{text!r}: expected a ROS namespace such as /run2 '
                                         f'(letters, digits, _; not starting with a digit)')
    return name


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument('--fl', choices=LAWS, default='hill', help='force-length law (hill)')
    parser.add_argument('--fv', choices=LAWS, default='hill', help='force-velocity law (hill)')
    parser.add_argument('--hops', type=_ranged(int, 1, MAX_RUN_HOPS), default=20,
                        help='apexes to simulate and analyse (20)')
    parser.add_argument('--release-height', type=_ranged(float, *RELEASE_RANGE, what='m'),
                        help="initial drop height [m] (default: the pattern's release_height)")
    parser.add_argument('--pattern', type=Path,
                        help='activation pattern file (default: config/patterns/<fl>_<fv>.yaml)')
    parser.add_argument('--perturb-every', type=_ranged(int, 0, 100000), default=4,
                        metavar='K', help='drop from the fixed-point estimate ± δ every K '
                        'natural apexes (4; 0 = never)')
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
    parser.add_argument('--max-wait', type=_ranged(float, 0.0, 1.0, what='s'), default=0.005,
                        metavar='S', help='realtime: how long past its deadline a step may wait '
                        'for its own answer before the last force is held (0.005; 0 = never '
                        'wait, a plant that holds)')
    parser.add_argument('--trigger', choices=TRIGGERS, default='apex',
                        help='what restarts the activation pattern (apex, as in the paper)')
    parser.add_argument('--visualize', action='store_true',
                        help='also run the visualizer (hopper/markers, /joint_states)')
    parser.add_argument('--foxglove', type=_ranged(int, 1, 65535), metavar='PORT',
                        help='also serve the run to Foxglove on ws://localhost:PORT (the bridge '
                        'node, and the visualizer)')
    parser.add_argument('--record', type=Path, metavar='DIR',
                        help='the analysis node records hopper/apex and hopper/apex_event into '
                        'this bag directory')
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
    parser.add_argument('--namespace', type=_namespace, default='',
                        help='ROS namespace of every node and topic of the run (default: /)')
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
    parser = subparsers.add_parser('suite', help='run the hopping loop and summarise the '
                                   'return map', description=DESCRIPTION)
    add_arguments(parser)
    parser.set_defaults(func=run_from_args)
    return parser


def run_from_args(args: argparse.Namespace) -> int:
    from hop_ros.suite.config import UsageError, make_config, run_timeout
    from hop_ros.suite.run import EXIT_USAGE, Interrupt, SuiteRun, log_to_stderr

    # The last resort of the runner's bound, armed before its first DDS call: a hang that no
    # deadline of ours can end (inside ROS or DDS) dumps every thread's stack to stderr and
    # exits 1; the nodes then stop themselves, since the runner's pipe to them closes.
    faulthandler.dump_traceback_later(run_timeout(args) + HANG_MARGIN, exit=True)
    # The handlers hold for the whole command: a Ctrl-C during the checks, the offline model
    # or the teardown is the same clean stop.
    with Interrupt() as interrupt:
        run = SuiteRun(args.domain_id, args.namespace, interrupt, log_to_stderr)
        try:
            try:
                cfg = make_config(args)
            except UsageError as exc:
                print(f'hop-ros suite: error: {exc}', file=sys.stderr)
                return EXIT_USAGE
            if interrupt.signal is not None:
                return 130
            status, summary = run.run(cfg)
            # Reported before our own participant goes: a hang in its teardown loses nothing.
            return report(cfg, status, summary)
        finally:
            faulthandler.dump_traceback_later(TEARDOWN_BOUND, exit=True)
            run.close()


def report(cfg, status: int, summary: dict[str, Any]) -> int:
    """Print the summary and write --summary-json; the command's exit status."""
    from hop_ros.suite.run import EXIT_FAILED, EXIT_USAGE
    from hop_ros.suite.summary import format_summary, write_summary

    if not cfg.quiet:
        print(format_summary(summary), flush=True)
    if cfg.summary_json is not None:
        try:
            write_summary(cfg.summary_json, summary)
        except OSError as exc:
            # The run's results were printed above; say in one line why the file is missing.
            print(f'hop-ros suite: error: --summary-json {cfg.summary_json}: cannot write '
                  f'({exc.strerror or exc})', file=sys.stderr)
            return EXIT_USAGE
    if status in (EXIT_FAILED, EXIT_USAGE):
        prefix = 'error: ' if status == EXIT_USAGE else ''
        print(f'hop-ros suite: {prefix}{summary["status"]}', file=sys.stderr)
    return status


def build_parser(prog: str = 'hop-ros suite') -> argparse.ArgumentParser:
    return add_arguments(argparse.ArgumentParser(prog=prog, description=DESCRIPTION))


def main(argv: list[str] | None = None) -> int:
    from hop_ros.suite.run import CONTAINER_FLAG

    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == [CONTAINER_FLAG] and len(argv) == 2:
        from hop_ros.suite.composed import container_main
        return container_main(argv[1])
    args = build_parser('python -m hop_ros.suite').parse_args(argv)
    return run_from_args(args)
