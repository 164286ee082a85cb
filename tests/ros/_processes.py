"""Node processes for module-scoped fixtures (one run shared by several tests of a module).

The function-scoped ``spawn``/``node_proc`` fixtures cannot serve a module fixture; this is the
same thing (own ROS domain, own process groups, logs in a directory, everything stopped) for a
longer scope. Waits are bounded and poll conditions.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

from _domains import next_domain
from _spawn import Spawner
from hop_ros import rosenv

ROOT = Path(__file__).resolve().parents[2]


class Processes:
    """Starts ``python -m hop_ros.nodes.<node>`` children in one domain; stops them all."""

    def __init__(self, log_dir: Path) -> None:
        self.domain = next_domain()
        env = rosenv.ros_env(self.domain, override=True)
        env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [
            p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
        self.env = env
        self.spawner = Spawner(env, log_dir)
        self.procs: dict[str, subprocess.Popen] = {}

    def node(self, name: str, *ros_args: str, params_file: bool = True,
             args: tuple[str, ...] = ()) -> subprocess.Popen:
        cmd = [sys.executable, '-m', f'hop_ros.nodes.{name}', *args, '--ros-args']
        if params_file:
            cmd += ['--params-file', str(ROOT / 'config' / f'{name}.yaml')]
        cmd += list(ros_args)
        self.procs[name] = self.spawner(cmd, name=name)
        return self.procs[name]

    def output(self, name: str) -> str:
        return self.spawner.output(self.procs[name])

    def outputs(self) -> str:
        return '\n'.join(f'--- {n}\n{self.output(n)[-2000:]}' for n in self.procs)

    def wait_output(self, name: str, pattern: str, timeout: float) -> re.Match | None:
        """The first match of ``pattern`` in ``name``'s log, waiting (bounded) for it."""
        deadline = time.monotonic() + timeout
        while True:
            match = re.search(pattern, self.output(name))
            if match or time.monotonic() > deadline or self.procs[name].poll() is not None:
                return match or re.search(pattern, self.output(name))
            time.sleep(0.05)

    def stop(self, name: str) -> int | None:
        return rosenv.stop(self.procs[name])

    def stop_all(self) -> dict[str, int | None]:
        return dict(zip(self.procs, self.spawner.stop_all()))
