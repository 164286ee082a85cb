"""What the hop_ros nodes share: QoS profiles, parameter declaration, stamps, and main().

Nothing here holds state; every helper takes the node it works on.

Parameter style (as in ros2/demos): every parameter is declared with a ParameterDescriptor that
has a description and, for numbers, a FloatingPointRange/IntegerRange, so out-of-range values are
refused by rclpy itself (at startup and at runtime); string choices are checked by the nodes and
listed in ``additional_constraints``. A user error at startup is raised as :class:`StartupError`,
which :func:`run_node` turns into one log line and exit status 2.
"""

from __future__ import annotations

import gc
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hop_ros import rosenv
from hop_ros.interfaces import EXECUTORS, Qos

def profile(qos: Qos) -> QoSProfile:
    """The rclpy QoSProfile of one of hop_ros.interfaces' QoS definitions."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local
                    else DurabilityPolicy.VOLATILE))


class StartupError(Exception):
    """A user error found while a node starts: one line naming the value and what was expected."""


# ---------------------------------------------------------------------------------------------
# Parameters

def descriptor(text: str, *, floats: tuple[float, float] | None = None,
               ints: tuple[int, int] | None = None, ptype: int | None = None
               ) -> ParameterDescriptor:
    """A ParameterDescriptor with a description and, for numbers, the allowed range."""
    desc = ParameterDescriptor(description=text)
    if floats:
        desc.floating_point_range = [FloatingPointRange(from_value=floats[0],
                                                        to_value=floats[1])]
    if ints:
        desc.integer_range = [IntegerRange(from_value=ints[0], to_value=ints[1])]
    if ptype is not None:
        desc.type = ptype
    return desc


def declare_float(node, name: str, default: float, lo: float, hi: float, description: str,
                  read_only: bool = False, step: float = 0.0):
    return node.declare_parameter(name, float(default), ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_DOUBLE, description=description,
        read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                 step=float(step))])).value


def declare_int(node, name: str, default: int, lo: int, hi: int, description: str,
                read_only: bool = False):
    return node.declare_parameter(name, int(default), ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_INTEGER, description=description,
        read_only=read_only,
        integer_range=[IntegerRange(from_value=int(lo), to_value=int(hi), step=1)])).value


def declare_bool(node, name: str, default: bool, description: str, read_only: bool = False):
    return node.declare_parameter(name, bool(default), ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_BOOL, description=description,
        read_only=read_only)).value


def declare_string(node, name: str, default: str, description: str,
                   choices: Sequence[str] | None = None, read_only: bool = False):
    """A string parameter; with ``choices`` the startup value is checked (StartupError)."""
    constraints = f'one of: {", ".join(choices)}' if choices else ''
    value = node.declare_parameter(name, str(default), ParameterDescriptor(
        name=name, type=ParameterType.PARAMETER_STRING, description=description,
        additional_constraints=constraints, read_only=read_only)).value
    if choices is not None:
        error = choice_error(name, value, choices)
        if error:
            raise StartupError(error)
    return value


def choice_error(name: str, value: Any, choices: Sequence[str]) -> str | None:
    """The one-line complaint about ``value`` not being one of ``choices`` (None if it is)."""
    if value in choices:
        return None
    return f'{name}={value!r}: expected one of {", ".join(choices)}'


def check_parameter_overrides(node) -> None:
    """StartupError naming the parameter overrides ``node`` received but did not declare.

    rclpy (allow_undeclared_parameters off) silently drops an override nobody declares, so a
    typo (``-p releas_height:=1.3``) would run with the default. ``node._parameter_overrides``
    holds every override addressed to this node: ``-p`` and ``--params-file`` entries under
    ``/**``, ``/*`` or the node's own name (rcl matches them to the node), and rclpy's
    ``parameter_overrides=``. Call it once the node has declared its parameters (run_node does,
    after building the node; a composing runner does the same for each node it builds).
    """
    import difflib

    declared = sorted(node._parameters)
    unknown = sorted(name for name in node._parameter_overrides if name not in declared)
    if not unknown:
        return
    parts = []
    for name in unknown[:5]:
        close = difflib.get_close_matches(name, declared, n=1)
        shown = name if len(name) <= 60 else name[:57] + '...'
        parts.append(f'{shown!r}' + (f' (did you mean {close[0]!r}?)' if close else ''))
    more = f' and {len(unknown) - 5} more' if len(unknown) > 5 else ''
    raise StartupError(f'parameter{"s" if len(unknown) > 1 else ""} {", ".join(parts)}{more} '
                       f'not declared by {node.get_name()}')


def changed_values(params) -> dict[str, Any]:
    """{name: value} of a list of rclpy Parameters (what a set-parameters callback receives)."""
    return {p.name: p.value for p in params}


# ---------------------------------------------------------------------------------------------
# Stamps: the simulation clock travels as integer nanoseconds so that matching is exact.

def time_msg(ns: int) -> Time:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def finite(x: Any) -> bool:
    return isinstance(x, float) and math.isfinite(x)


# ---------------------------------------------------------------------------------------------
# main()

SPIN_SLICE = 0.5  # [s]


def make_executor(kind: str, context=None):
    """'events' (rclpy.experimental.EventsExecutor, the faster) or 'single' (SingleThreaded)."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def catch_stop_signals():
    """From now on SIGINT and SIGTERM complete the returned future (with the first signal's
    number) instead of raising KeyboardInterrupt. run_nodes installs this before it builds the
    nodes: a Ctrl-C sent while they were being built (a test sends it at a node's ready line)
    was lost twice in a stress round, and the bridge and the recorder ran on (inferred: raised
    inside a middleware or SDK callback, where it was swallowed)."""
    from rclpy.task import Future

    stop = Future()

    def on_signal(signum, _frame):
        if not stop.done():
            stop.set_result(signum)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    return stop


def spin_until_stopped(executor, stop, done=None, context=None) -> int | None:
    """Spin until ``stop`` (:func:`catch_stop_signals`) or ``done`` completes, or the context
    shuts down; the signal number, or None.

    rclpy's own signal handling must be off
    (``rclpy.init(signal_handler_options=SignalHandlerOptions.NO)``): the EventsExecutor of these
    wheels neither runs callbacks from spin(), spin_once() or an unbounded
    spin_until_future_complete(), nor notices a shut-down context, and an interrupt raised inside
    one of its callbacks surfaces as a RuntimeError (measured here). So the handlers only complete
    the future being spun on, which returns a busy executor, and spinning goes in bounded slices.
    """
    import rclpy
    from rclpy.task import Future

    until = Future()
    for future in (stop, done):
        if future is not None:
            future.add_done_callback(lambda _f: until.done() or until.set_result(None))
    while not until.done() and rclpy.ok(context=context):
        executor.spin_until_future_complete(until, timeout_sec=SPIN_SLICE)
    return stop.result() if stop.done() else None


def executor_option(rest: Sequence[str]) -> tuple[dict, str]:
    """The only option our nodes take besides the ROS arguments: ``--executor events|single``."""
    if not rest:
        return {}, 'events'
    if len(rest) == 2 and rest[0] == '--executor' and rest[1] in EXECUTORS:
        return {}, rest[1]
    raise StartupError(f'arguments {" ".join(rest)!r}: expected only --executor '
                       f'{"|".join(EXECUTORS)} before --ros-args')


def rcl_error() -> type[Exception]:
    """rclpy's C-extension error (a writer's backpressure, a context shut down): re-exported
    in no module common to Jazzy and Kilted."""
    from rclpy.impl.implementation_singleton import rclpy_implementation
    return rclpy_implementation.RCLError


def user_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that are a user's mistake (a value, a file): one log line, exit status 2."""
    from rclpy.exceptions import ParameterException

    from hop_ros.bag.errors import BagError
    from hop_ros.model.errors import ModelInputError
    return (StartupError, ModelInputError, ParameterException, BagError)


def run_node(factory: Callable[..., Any], args: Sequence[str] | None = None,
             name: str = 'node', options: Callable[[Sequence[str]], tuple[dict, str]]
             = executor_option) -> int:
    """One node's main(): ``run_nodes([factory], ...)``."""
    return run_nodes([factory], args, name, options)


def run_nodes(factories: Sequence[Callable[..., Any]], args: Sequence[str] | None = None,
              name: str = 'node', options: Callable[[Sequence[str]], tuple[dict, str]]
              = executor_option, end_when_done: bool = True) -> int:
    """Init rclpy with ``args`` (sys.argv by default), build the nodes, spin them, return a status.

    ``options`` turns the non-ROS arguments into keyword arguments for every factory and the
    executor kind (default: only ``--executor events|single``). A node's ``done`` future (the
    simulator's) ends the spin when it completes -- with ``end_when_done`` false (nodes composed
    in one process, which must outlive the run's last events) only if it ended in failure. A
    node with ``finish_run(executor)`` gets that call after the spin (the recorder drains what
    DDS already delivered). Status: 0 after Ctrl-C/SIGTERM or a finished run, 2 for a user
    error (one log line naming the value), as every hop_ros command; else the first non-zero
    ``exit_status`` of a node.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else args)
    stop = catch_stop_signals()
    rosenv.remove_empty_ports()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - a malformed --ros-args line is a user error
        print(f'[{name}] cannot start: {one_line(exc)}', file=sys.stderr)
        return 2
    orphaned = exit_with_parent()
    nodes: list[Any] = []
    status = 0
    try:
        kwargs, executor_kind = options(remove_ros_args(argv)[1:])
        # What the imports left (~120,000 objects) would be traversed by the process's first
        # full collection, early in the run: 30-110 ms in each node beside a busy core, as long
        # as a realtime pattern node's lead. Collected now and frozen, it is never traversed
        # again. Before the nodes are built, so that the time from a node's ready line to its
        # spin stays as short as it was: with the collection there, a Ctrl-C right after the
        # ready line left a Jazzy node printing a traceback from a half-made rclpy Future
        # (inferred: one CI run).
        gc.collect()
        gc.freeze()
        executor = make_executor(executor_kind)
        ended = Future()
        for factory in factories:
            node = factory(**kwargs)
            nodes.append(node)
            check_parameter_overrides(node)
            executor.add_node(node)
            done = getattr(node, 'done', None)
            if done is not None:
                done.add_done_callback(lambda _f, n=node: _on_done(n, ended, end_when_done))
        spin_until_stopped(executor, stop, ended)
        # A stop signal from here on must not cut the bounded wait below short, nor (SIGTERM's
        # default) end the process without its teardown: a runner stops a finished run's nodes
        # at once, and its SIGINT, raised inside the simulator's wait, can cost a recorder beside
        # the run its last events (a stress round's bag lacked the last four). Teardown ignores
        # them as well.
        _ignore_stop_signals()
        # Let what was published reach every reader before the process (and with it the
        # reliable writers' resend buffers) goes away: everything when the run ended by itself;
        # after a stop signal the durable events (a reader matched late gets those by repair).
        # Once the runner is gone, a short wait: for the other readers (ORPHAN_FLUSH_BOUND).
        bound = ORPHAN_FLUSH_BOUND if orphaned.is_set() else FLUSH_BOUND
        end = time.monotonic() + bound
        acked = [flush(node, max(0.0, end - time.monotonic()), durable_only=not ended.done())
                 for node in nodes]
        if not all(acked):
            _log_warning(name, f'not every reader had acknowledged the last messages after '
                               f'{bound:g} s: some may not have arrived')
        for node in nodes:
            finish = getattr(node, 'finish_run', None)
            if finish is not None:
                finish(executor)
    except user_errors() as exc:
        _log_error(name, one_line(exc))
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # A second Ctrl-C (or a wrapper forwarding the signal again) must not interrupt the
        # teardown half-way: that aborts inside the middleware instead of exiting.
        _ignore_stop_signals()
        for node in reversed(nodes):
            node.destroy_node()
            # A node that failed at its job after starting (the recorder's disk is full) says so.
            status = status or int(getattr(node, 'exit_status', 0) or 0)
        rclpy.try_shutdown()
    return status


def _ignore_stop_signals() -> None:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def _on_done(node, ended, end_when_done: bool) -> None:
    if (end_when_done or getattr(node, 'exit_status', 0)) and not ended.done():
        ended.set_result(None)


FLUSH_BOUND = 2.0    # [s] a stopping process's wait for its readers' acknowledgements, in all
# Once the runner has gone, its readers never acknowledge, and the clean stop must fit in
# PARENT_GRACE (waiting the full bound, a run's simulator and analysis were forced out and left
# their shared-memory segments behind).
ORPHAN_FLUSH_BOUND = 0.5   # [s]
PARENT_GRACE = 1.8   # [s] from the parent's death to a forced exit if the clean stop hangs


def exit_with_parent() -> threading.Event:
    """With rosenv.PARENT_PIPE_ENV set: SIGTERM ourselves when stdin closes (the runner has gone).

    Works through wrappers that keep standard input (``ros2 run``), unlike PR_SET_PDEATHSIG,
    which would only watch the wrapper. The SIGTERM goes through our own handler, so the node
    stops cleanly and releases its DDS resources; if that hangs, the process exits anyway.
    Returns an event that is set once the runner has gone (never without the variable).
    """
    import os

    from hop_ros.rosenv import PARENT_PIPE_ENV

    orphaned = threading.Event()
    if os.environ.get(PARENT_PIPE_ENV) != '1':
        return orphaned

    def watch() -> None:
        try:
            while os.read(0, 4096):
                pass
        except OSError:
            pass
        orphaned.set()
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(PARENT_GRACE)
        os._exit(1)

    threading.Thread(target=watch, name='exit_with_parent', daemon=True).start()
    return orphaned


def flush(node, timeout: float = FLUSH_BOUND, durable_only: bool = False) -> bool:
    """Wait (bounded) until every reader has acknowledged what ``node`` published (with
    ``durable_only``: on its transient-local topics), the durable topics first; True if all
    did within ``timeout``."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy

    def durable(publisher) -> bool:
        return publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    end = time.monotonic() + timeout
    # The events first: a recorder far behind on the 1 kHz states would otherwise use up the
    # whole bound on them, and the process would go with the run's last events unacknowledged
    # (a stress round's recorder lacked the last two apexes).
    for publisher in sorted(node.publishers, key=lambda p: not durable(p)):
        if durable_only and not durable(publisher):
            continue
        left = end - time.monotonic()
        if left <= 0 or not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            return False
    return True


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (what a user error prints)."""
    return ' '.join(str(exc).split())


def _log_warning(name: str, text: str) -> None:
    import rclpy.logging
    rclpy.logging.get_logger(name).warning(text)


def _log_error(name: str, text: str) -> None:
    # Through a bare logger of the process's name: the node may not exist (its __init__ raised).
    import rclpy.logging
    rclpy.logging.get_logger(name).error(text)
