"""The node processes of a run: started as ``ros2 run`` would, stopped as Ctrl-C would.

Each child leads its own process group (session), and is stopped by signalling the group --
SIGINT, then SIGTERM, then SIGKILL, each bounded (:func:`hop_ros.rosenv.stop`) -- so the node
behind a ``ros2 run`` wrapper gets the signal too. Each child's standard input is a pipe whose
other end only this process holds: if the runner dies, even by SIGKILL, the pipe closes and the
nodes stop themselves (:func:`hop_ros.nodes.common.exit_with_parent`).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Collection

from hop_ros import rosenv
from hop_ros.interfaces import (ACTIVATION_PATTERN, ACTUATOR, ANALYSIS, BRIDGE, SIMULATOR,
                                VISUALIZER)

# The simulator stops stepping first; the analysis node, which closes its bag, and the viewers,
# which show the end, are signalled last.
STOP_ORDER = (SIMULATOR, ACTIVATION_PATTERN, ACTUATOR, ANALYSIS, VISUALIZER, BRIDGE)
COMPOSED = 'composed'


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


def node_command(node: str, params_file: Path, use_ros2: bool, executor: str,
                 namespace: str = '') -> list[str]:
    # Every node's main() takes `--executor events|single` besides the ROS arguments.
    args = ['--executor', executor, '--ros-args', '--params-file', str(params_file)]
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    if use_ros2:
        return ['ros2', 'run', 'hop_ros', node, *args]
    return rosenv.node_command(f'hop_ros.nodes.{node}', args)


def write_params_file(path: Path, params: dict[str, Any]) -> Path:
    """A ROS params file for one node process (``/**`` matches the one node it holds)."""
    import yaml

    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}, sort_keys=False),
                    encoding='utf-8')
    return path


def child_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` plus, when hop_ros is not installed, the checkout on PYTHONPATH."""
    import importlib.util

    env = dict(env)
    spec = importlib.util.find_spec('hop_ros')
    root = Path(__file__).resolve().parents[2]
    origin = str(Path(spec.origin).resolve().parents[1]) if spec and spec.origin else str(root)
    site = {str(Path(p).resolve()) for p in sys.path if p and 'site-packages' in p}
    if origin not in site:
        parts = [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
        if origin not in parts:
            env['PYTHONPATH'] = os.pathsep.join([origin] + parts)
    env[rosenv.PARENT_PIPE_ENV] = '1'
    return env


@dataclass
class Child:
    name: str
    proc: subprocess.Popen
    log: Path | None
    may_finish: bool      # exiting with status 0 by itself is the end of its job, not a fault


class Children:
    """The processes of one run."""

    def __init__(self, env: dict[str, str], log_dir: Path | None) -> None:
        self.env = child_env(env)
        self.log_dir = log_dir
        self.children: list[Child] = []

    def start(self, name: str, cmd: list[str], may_finish: bool = False) -> Child:
        log = None
        out: Any = None
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = self.log_dir / f'{name}.log'
            out = open(log, 'wb')
        try:
            proc = rosenv.start(cmd, self.env, stdin=subprocess.PIPE, stdout=out,
                                stderr=subprocess.STDOUT if out else None)
        finally:
            if out is not None:
                out.close()
        child = Child(name, proc, log, may_finish)
        self.children.append(child)
        return child

    def failed(self) -> Child | None:
        """A child that exited when it should not have (or with an error), if any."""
        for child in self.children:
            code = child.proc.poll()
            if code is not None and not (code == 0 and child.may_finish):
                return child
        return None

    def last_error(self, child: Child) -> str | None:
        """The last error line the child logged (with --log-dir), to pass on to the user."""
        if child.log is None or not child.log.exists():
            return None
        lines = [line for line in child.log.read_text(errors='replace').splitlines()
                 if 'ERROR' in line or 'error:' in line]
        return lines[-1].strip() if lines else None

    def pids(self) -> dict[str, int]:
        return {c.name: c.proc.pid for c in self.children}

    def stop_all(self, up: Collection[str]) -> dict[str, int | None]:
        """Signal every child (the simulator first), then wait for all of them together.
        A child whose node is ``up`` (in the graph: past its imports) gets Ctrl-C; one that may
        still be starting gets SIGTERM, which SIGINT would interrupt mid-import with a
        KeyboardInterrupt traceback (rosenv.stop_all)."""
        order = {name: i for i, name in enumerate(STOP_ORDER + (COMPOSED,))}
        children = sorted(self.children, key=lambda c: order.get(c.name, 0))
        codes = rosenv.stop_all([c.proc for c in children],
                                first=[signal.SIGINT if c.name in up else signal.SIGTERM
                                       for c in children])
        for child in children:
            if child.proc.stdin is not None:
                child.proc.stdin.close()
        return {c.name: code for c, code in zip(children, codes)}
