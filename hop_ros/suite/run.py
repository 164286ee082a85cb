"""One run of the suite: check the domain, start the nodes, wait until the run is complete, stop.

Ctrl-C (SIGINT) or SIGTERM at any point stops every child cleanly and still writes what there is;
the handlers stay in place until the command returns, so a second Ctrl-C never surfaces as a
traceback. Exit status: 0 done, 1 a node failed or the run timed out, 2 bad input or a domain
already in use, 130 interrupted.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hop_ros import rosenv
from hop_ros.interfaces import DISCOVERY_WINDOW, LOOP_NODES, SIMULATOR
from hop_ros.suite.config import SuiteConfig
from hop_ros.suite.processes import (COMPOSED, Children, node_command, ros2_run_available,
                                     write_params_file)
from hop_ros.suite.summary import base_summary, fill_results, offline_reference

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
CONTAINER_FLAG = '--composed-container'
POLL = 0.05              # [s] slice of the runner's own spinning


class Interrupt:
    """Ctrl-C / SIGTERM: a flag the run polls; installed for the whole command."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._old: dict[int, Any] = {}

    def __enter__(self) -> Interrupt:
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, _frame) -> None:
        self.signal = self.signal or signum

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)


class SuiteRun:
    """One run: the runner's ROS node comes up first (so that discovery of another run in the
    domain proceeds while the configuration is checked), then :meth:`run` does the rest."""

    def __init__(self, domain_id: int | None, namespace: str, interrupt: Interrupt,
                 log) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from hop_ros.suite.observer import RunObserver

        self.t_start = time.monotonic()
        self.interrupt = interrupt
        self.log = log
        if domain_id is not None:
            # --domain-id wins over an inherited ROS_DOMAIN_ID (for us and every child).
            os.environ['ROS_DOMAIN_ID'] = str(domain_id)
        self.env = rosenv.apply_ros_defaults()
        self.domain = int(self.env['ROS_DOMAIN_ID'])
        self.context = rclpy.Context()
        rosenv.remove_empty_ports()
        # Our own signal handling: Ctrl-C must stop the children, not just our context.
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.observer = RunObserver(self.context, namespace)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.observer.node)

    def close(self) -> None:
        import rclpy

        self.observer.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def run(self, cfg: SuiteConfig) -> tuple[int, dict[str, Any]]:
        self.cfg = cfg
        self.deadline = self.t_start + cfg.timeout
        self.ros2 = ros2_run_available()
        self.use_ros2 = self.ros2 and not cfg.composed
        launcher = COMPOSED if cfg.composed else 'ros2 run' if self.use_ros2 else 'python -m'
        self.summary = summary = base_summary(cfg, self.domain, launcher)
        self.children = Children(self.env, cfg.log_dir)
        self._stop_starting = False
        observer, executor = self.observer, self.executor
        observer.expect_fit(cfg.min_pairs, cfg.fit_halfwidth)
        workdir = Path(tempfile.mkdtemp(prefix='hop_suite_'))
        status, reason = EXIT_FAILED, 'not started'
        try:
            if not cfg.quiet:
                self.log(f'M[{cfg.fl},{cfg.fv}], {cfg.hops} apexes, {cfg.mode}, domain '
                         f'{self.domain}, {launcher}')
            # The core's prediction first: it also gives discovery time to find another run.
            summary['offline'] = offline_reference(cfg)
            status, reason = self._check_domain()
            if status == EXIT_OK:
                self._start_nodes(workdir)
                observer.own_groups = set(self.children.pids().values())
                status, reason = self._wait()
        finally:
            summary['pids'] = self.children.pids()
            summary['exit_codes'] = self.children.stop_all(self._up())
            # What the nodes published until they stopped (the last pairs may be in flight).
            executor.spin_once(timeout_sec=0.0)
            fill_results(summary, observer, cfg.control_period)
            shutil.rmtree(workdir, ignore_errors=True)
        summary['status'] = reason
        summary['wall_time'] = time.monotonic() - self.t_start
        return status, summary

    def _up(self) -> set[str]:
        """Which children are past their imports: those whose nodes the graph shows. With
        another run in the domain its nodes carry the same names, so none count."""
        if self._stop_starting:
            return set()
        names = self.observer.nodes_up()
        return names | ({COMPOSED} if names & set(LOOP_NODES) else set())

    def _domain_taken(self, other: str) -> tuple[int, str]:
        namespace = self.cfg.namespace or '/'
        return EXIT_USAGE, (f'domain {self.domain}, namespace {namespace} already has a '
                            f'simulator ({other}): one run per domain and namespace; choose '
                            f'another with --domain-id N or --namespace /NAME')

    def _check_domain(self) -> tuple[int, str]:
        # The window runs from the runner's start: the checks and the offline model overlap it.
        while time.monotonic() < self.t_start + DISCOVERY_WINDOW:
            if self.interrupt.signal is not None:
                return EXIT_INTERRUPTED, 'interrupted'
            self.executor.spin_once(timeout_sec=POLL)
        other = self.observer.other_run()
        return self._domain_taken(other) if other else (EXIT_OK, 'started')
    def _start_nodes(self, workdir: Path) -> None:
        cfg = self.cfg
        # Viewers always run as processes of their own: their load stays off a composed loop.
        for name, params in cfg.extra_params.items():
            self._start(name, workdir, params, self.ros2)
        if cfg.composed:
            spec = workdir / 'composed.json'
            spec.write_text(json.dumps({'params': cfg.node_params, 'executor': cfg.executor,
                                        'namespace': cfg.namespace}), encoding='utf-8')
            self.children.start(COMPOSED, rosenv.node_command(
                'hop_ros.suite', [CONTAINER_FLAG, str(spec)]))
            return
        # All at once: the simulator's start gate waits for the actuator and the pattern node,
        # and every event is durable, so no order is needed.
        for name in LOOP_NODES:
            self._start(name, workdir, cfg.node_params[name], self.use_ros2)

    def _start(self, name: str, workdir: Path, params: dict, use_ros2: bool) -> None:
        params_file = write_params_file(workdir / f'{name}.yaml', params)
        self.children.start(name, node_command(name, params_file, use_ros2, self.cfg.executor,
                                               self.cfg.namespace),
                            may_finish=name == SIMULATOR)

    def _wait(self) -> tuple[int, str]:
        cfg, observer, executor = self.cfg, self.observer, self.executor
        reported = 0
        while True:
            if self.interrupt.signal is not None:
                return EXIT_INTERRUPTED, 'interrupted'
            executor.spin_once(timeout_sec=POLL)
            if observer.complete(cfg.hops):
                return EXIT_OK, 'done'
            other = observer.other_run()
            if other is not None:
                # Found late (discovery under load): the older run keeps the domain, and ours
                # are stopped while some may still be starting.
                self._stop_starting = True
                return self._domain_taken(other)
            outcome = observer.outcome()
            code = outcome['result'].get('exit_status') if outcome is not None else 0
            if code:
                # The simulator ended in failure (no actuator, the mass left the model, another
                # run in the domain); it logged the reason in one line.
                return (EXIT_USAGE if code == 2 else EXIT_FAILED), (
                    f'simulator: {outcome["result"].get("reason")}')
            failed = self.children.failed()
            if failed is not None:
                code = failed.proc.returncode
                line = self.children.last_error(failed)
                return (EXIT_USAGE if code == 2 else EXIT_FAILED), (
                    f'node {failed.name} exited with status {code}'
                    + (f': {line}' if line else ''))
            if time.monotonic() > self.deadline:
                return EXIT_FAILED, (f'timeout after {cfg.timeout:g} s with '
                                     f'{len(observer.pairs)}/{cfg.hops} apexes analysed')
            if not cfg.quiet and len(observer.pairs) >= reported + 10:
                reported = len(observer.pairs) // 10 * 10
                self.log(f'{reported}/{cfg.hops} apexes analysed')


def log_to_stderr(text: str) -> None:
    print(f'[suite] {text}', file=sys.stderr, flush=True)
