"""Shared fixtures. ROS tests run real rclpy nodes over real DDS, each test in its own domain."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import pytest

# Before anything loads rclpy: DDS stays on loopback, and a stray RMW choice cannot kill us.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
if os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
    del os.environ['RMW_IMPLEMENTATION']

from hop_ros import rosenv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
# Domain ids for this pytest process: a per-process random base, then one id per test, so two
# test runs side by side (or a user's graph on the default domain) never hear each other.
_BASE = rosenv.pick_domain_id()
_COUNTER = itertools.count()


def _next_domain() -> int:
    lo, hi = rosenv.DOMAIN_RANGE
    return lo + (_BASE + next(_COUNTER)) % (hi - lo + 1)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A domain id of this test's own, also set in os.environ for in-process rclpy contexts."""
    domain = _next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domain


@pytest.fixture
def ros_context(ros_domain):
    """An initialised rclpy context on the test's domain, shut down afterwards."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


class Spawner:
    """Starts child processes in the test's domain and guarantees they are stopped."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        self.env = env
        self.log_dir = log_dir
        self.procs: list[tuple[subprocess.Popen, Path]] = []
        # Fast DDS files that SIGKILLed children held: {path: (st_dev, st_ino)}.
        self.killed_files: dict[str, tuple[int, int]] = {}

    def __call__(self, cmd, name: str | None = None, env: dict[str, str] | None = None,
                 **kwargs) -> subprocess.Popen:
        name = name or Path(str(cmd[-1] if cmd else 'proc')).name
        log = self.log_dir / f'{len(self.procs):02d}_{name}.log'
        fh = open(log, 'wb')
        proc = rosenv.start(cmd, env if env is not None else self.env, stdout=fh,
                            stderr=subprocess.STDOUT, **kwargs)
        fh.close()
        self.procs.append((proc, log))
        return proc

    def output(self, proc: subprocess.Popen) -> str:
        for p, log in self.procs:
            if p is proc:
                return log.read_text(errors='replace')
        raise KeyError(proc)

    def kill(self, proc: subprocess.Popen, timeout: float = 10.0) -> int | None:
        """SIGKILL ``proc``'s process group, as a crash would, and remove the Fast DDS files
        it leaves (looked up while it still holds them: nothing tells afterwards)."""
        import signal

        held = rosenv.held_shm_files(proc.pid)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        status = proc.wait(timeout)
        self.killed_files.update(held)
        rosenv.clean_shm(held)
        return status

    def stop_all(self) -> None:
        # rosenv.stop removes what a process it had to SIGKILL left and no live process holds.
        # The test's other participants may still have mapped some of it (the killed one's
        # segment, its ports): once all are stopped, those files are nobody's and go too.
        for proc, _ in reversed(self.procs):
            held = rosenv.held_shm_files(proc.pid) if proc.poll() is None else {}
            if rosenv.stop(proc) == -9:
                self.killed_files.update(held)
        rosenv.clean_shm(self.killed_files)


@pytest.fixture
def spawn(ros_domain, tmp_path):
    """spawn(cmd, name=...) -> Popen, in this test's domain; all stopped at teardown."""
    env = rosenv.ros_env(ros_domain, override=True)
    spawner = Spawner(env, tmp_path)
    try:
        yield spawner
    finally:
        spawner.stop_all()


@pytest.fixture(scope='session')
def python() -> str:
    return sys.executable
