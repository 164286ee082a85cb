"""What a suite run needs, validated before anything starts: :class:`SuiteConfig`.

Every check that can be made before a node starts is made here (the pattern, paths the run will
write, the release height against L0, and -- by building each node once, unseen, in
:mod:`hop_ros.suite.preflight` -- every node parameter, its name, type and range), so a mistake
is one line and exit status 2 before the first process exists.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
import math
from typing import Any

from hop_ros.interfaces import (ACTIVATION_PATTERN, ACTUATOR, ANALYSIS, BRIDGE, LOOP_NODES,
                                MAX_LEAD_STEPS, MAX_RUN_HOPS, SIMULATOR, VISUALIZER)

PROBE_TIMEOUT = 20.0   # [s] the simulator's start_timeout: no actuator answer -> a clear error
# [s] Realtime: how far ahead the pattern node publishes. The actuator cannot wait for a value,
# and beside a busy core the pattern node falls behind by tens of ms. Measured there (24 hops,
# offline S -0.26): with a lead of one step, 8-24 % of the answers lacked their own activation
# and S was -0.36 ... 0.42; with 100 ms, 10 of 12 runs had the lockstep S, -0.2603 (only the
# first flight's steps, where the force does nothing, lacked a value), two -0.366 and -0.258.
REALTIME_LEAD = 0.1


class UsageError(Exception):
    """A user error: printed as one line, exit status 2."""


@dataclass(frozen=True)
class SuiteConfig:
    """Everything a run needs; node parameters per node (what each process is given)."""

    fl: str
    fv: str
    hops: int
    pattern_file: Path
    release_height: float
    perturb_every: int
    perturb_size: float
    min_pairs: int
    fit_halfwidth: float
    control_period: float
    mode: str
    trigger: str
    composed: bool
    executor: str
    timeout: float
    domain_id: int | None
    namespace: str
    record: Path | None
    summary_json: Path | None
    log_dir: Path | None
    quiet: bool
    node_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    # Viewer nodes beside the loop (visualizer, bridge): their parameters, each its own process.
    extra_params: dict[str, dict[str, Any]] = field(default_factory=dict)


def run_timeout(args) -> float:
    """[s] --timeout, or by default a minute plus 2 s an apex."""
    return args.timeout if args.timeout is not None else 60.0 + 2.0 * args.hops


def make_config(args) -> SuiteConfig:
    """The run's configuration from parsed arguments (hop_ros.suite.cli); UsageError if bad."""
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.errors import ModelInputError
    from hop_ros.paths import pattern_path

    if args.hops > MAX_RUN_HOPS:
        raise UsageError(f'--hops {args.hops}: expected at most {MAX_RUN_HOPS} (the events of a '
                         f'run must fit the durable event history)')
    pattern_file = Path(args.pattern or pattern_path(args.fl, args.fv))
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
    _check_output_file('--summary-json', args.summary_json)
    _check_new_directory('--record', args.record)
    _check_new_directory('--log-dir', args.log_dir, may_exist=True)
    release = args.release_height if args.release_height is not None else pattern.release_height
    halfwidth = 2.0 * args.perturb_size if args.fit_halfwidth is None else args.fit_halfwidth
    params = node_parameters(args, pattern_file.resolve(), float(release), halfwidth)
    extras = extra_parameters(args)
    from hop_ros.suite.preflight import check_nodes
    check_nodes({**params, **extras}, args.namespace)
    # `-p simulator.release_height=...` wins over --release-height (the offline reference too);
    # the preflight has checked it is a number above L0.
    release = float(params[SIMULATOR]['release_height'])
    return SuiteConfig(
        fl=args.fl, fv=args.fv, hops=args.hops, pattern_file=pattern_file.resolve(),
        release_height=release, perturb_every=args.perturb_every,
        perturb_size=args.perturb_size, min_pairs=int(params[ANALYSIS]['min_pairs']),
        fit_halfwidth=float(params[ANALYSIS]['fit_halfwidth']),
        control_period=float(params[SIMULATOR]['control_period']),
        mode=str(params[SIMULATOR]['mode']), trigger=str(params[ACTIVATION_PATTERN]['trigger']),
        composed=args.composed, executor=args.executor,
        timeout=run_timeout(args), domain_id=args.domain_id, namespace=args.namespace,
        record=args.record.resolve() if args.record else None,
        summary_json=args.summary_json, log_dir=args.log_dir, quiet=args.quiet,
        node_params=params, extra_params=extras)


def lead_steps(control_period: float) -> int:
    """The pattern node's lead in realtime: REALTIME_LEAD in steps, within its range."""
    return min(MAX_LEAD_STEPS, max(1, math.ceil(REALTIME_LEAD / control_period - 1e-9)))


def node_parameters(args, pattern_file: Path, release: float,
                    halfwidth: float) -> dict[str, dict[str, Any]]:
    """Each node's parameters: the suite's choices, then the user's ``-p NODE.NAME=VALUE``."""
    realtime = args.mode == 'realtime'
    params: dict[str, dict[str, Any]] = {
        SIMULATOR: {'release_height': release, 'control_period': float(args.control_period),
                    'mode': args.mode, 'max_hops': int(args.hops),
                    'perturb_every': int(args.perturb_every),
                    'perturb_size': float(args.perturb_size),
                    # The start gate: the actuator and the pattern node listen before step 0.
                    'wait_for_nodes': [ACTUATOR, ACTIVATION_PATTERN],
                    'start_timeout': PROBE_TIMEOUT,
                    **({'max_wait': float(args.max_wait)} if realtime else {})},
        # Lockstep may wait for the stamped activation of each state; realtime never waits.
        ACTUATOR: {'fl_model': args.fl, 'fv_model': args.fv,
                   'activation_source': 'auto' if realtime else 'stamped',
                   'activation_timeout': 0.0 if realtime else 2.0},
        ACTIVATION_PATTERN: {'pattern_file': str(pattern_file), 'fl_model': args.fl,
                             'fv_model': args.fv, 'trigger': args.trigger,
                             'lead_steps': lead_steps(args.control_period) if realtime else 1},
        ANALYSIS: {'output': str(args.record.resolve()) if args.record else '',
                   'compression': args.compression, 'min_pairs': int(args.min_pairs),
                   'fit_halfwidth': float(halfwidth)},
    }
    for node, name, value in args.params:
        params[node][name] = value
    assert set(params) == set(LOOP_NODES)
    return params


def extra_parameters(args) -> dict[str, dict[str, Any]]:
    """The viewer nodes the run starts beside the loop, with their parameters."""
    extras: dict[str, dict[str, Any]] = {}
    if args.visualize or args.foxglove:
        extras[VISUALIZER] = {'rate': 30.0}
    if args.foxglove:
        _check_port(args.foxglove)
        extras[BRIDGE] = {'port': int(args.foxglove), 'host': '127.0.0.1'}
    return extras


def _check_port(port: int) -> None:
    """The bridge's port must be free now, not found taken after the run started."""
    import socket

    with socket.socket() as sock:
        try:
            sock.bind(('127.0.0.1', port))
        except OSError as exc:
            raise UsageError(f'--foxglove {port}: cannot serve on 127.0.0.1:{port} '
                             f'({exc.strerror or exc}); choose another port') from None


def _check_output_file(option: str, path: Path | None) -> None:
    """A file the run writes at its end: refused now if it could not be written then."""
    if path is None:
        return
    if path.is_dir():
        raise UsageError(f'{option} {path}: is a directory, expected a file')
    parent = path.resolve().parent
    existing = parent
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f'{option} {path}: {existing} is not a directory')
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f'{option} {path}: not writable')
    _try_write(option, path, existing)


def _try_write(option: str, path: Path, directory: Path) -> None:
    """Create and remove a file in ``directory``: what the mode bits cannot tell (a read-only
    mount, /proc) shows now, not after the run."""
    import tempfile

    try:
        with tempfile.NamedTemporaryFile(dir=directory, prefix='.hop_ros-check-'):
            pass
    except OSError as exc:
        raise UsageError(f'{option} {path}: cannot write in {directory} '
                         f'({exc.strerror or exc})') from None


def _check_new_directory(option: str, path: Path | None, may_exist: bool = False) -> None:
    if path is None:
        return
    if path.exists():
        if not path.is_dir():
            raise UsageError(f'{option} {path}: exists and is not a directory')
        if not may_exist and any(path.iterdir()):
            raise UsageError(f'{option} {path}: already exists and is not an empty directory '
                             f'(expected a new bag name)')
        _try_write(option, path, path)
        return
    _check_output_file(option, path)
