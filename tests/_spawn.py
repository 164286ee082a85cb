"""Child processes of a test: started in its domain and process groups, always stopped.

Used by the ``spawn`` fixture (tests/conftest.py) and by module-scoped fixtures
(tests/ros/_processes.py), so both start, log and stop children the same way.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

from hop_ros import rosenv


class Spawner:
    """Starts child processes in the test's domain and guarantees they are stopped."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        # A child that crashes or hangs shows where: faulthandler prints every thread's Python
        # stack on SIGSEGV/SIGABRT (wait() sends SIGABRT to a child that outlives its bound).
        self.env = {**env, 'PYTHONFAULTHANDLER': '1'}
        self.log_dir = log_dir
        self.procs: list[tuple[subprocess.Popen, Path]] = []
        # Fast DDS files that SIGKILLed children held: {path: (st_dev, st_ino)}.
        self.killed_files: dict[str, tuple[int, int]] = {}

    def __call__(self, cmd, name: str | None = None, env: dict[str, str] | None = None,
                 **kwargs) -> subprocess.Popen:
        name = name or Path(str(cmd[-1] if cmd else 'proc')).name
        log = self.log_dir / f'{len(self.procs):02d}_{name}.log'
        # Appending, so that what abort() adds to the log is not overwritten by the child.
        fh = open(log, 'ab')
        proc = rosenv.start(cmd, env if env is not None else self.env, stdout=fh,
                            stderr=subprocess.STDOUT, **kwargs)
        fh.close()
        self.procs.append((proc, log))
        return proc

    def _log(self, proc: subprocess.Popen) -> Path:
        for p, log in self.procs:
            if p is proc:
                return log
        raise KeyError(proc)

    def output(self, proc: subprocess.Popen) -> str:
        return self._log(proc).read_text(errors='replace')

    def wait(self, proc: subprocess.Popen, timeout: float) -> int:
        """``proc``'s exit status; a child still running after ``timeout`` s fails the test
        with its output, after SIGABRT has made it print its stacks."""
        import pytest

        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            pass
        self.abort(proc)
        pytest.fail(f'{proc.args[:4]}... still running after {timeout:g} s; its output:\n'
                    f'{self.output(proc)}', pytrace=False)

    def abort(self, proc: subprocess.Popen) -> None:
        """SIGABRT a hung ``proc`` so that its output ends with every thread's stack: the
        native ones first (gdb, where there is one), then Python's (faulthandler)."""
        # An abort leaves its Fast DDS files as a SIGKILL does: teardown removes them.
        self.killed_files.update(rosenv.held_shm_files(proc.pid))
        # Python's stacks stop at the call into C (a hang inside rclpy's Node() showed only
        # that); the native frames say which lock or wait inside the middleware it is.
        pids = sorted({*rosenv.group_members(proc.pid), *rosenv.descendants(proc.pid)})
        self._append(proc, native_stacks(pids))
        try:
            # A gdb cut off by its bound may leave the process stopped, deaf to the abort.
            os.kill(proc.pid, signal.SIGCONT)
            os.kill(proc.pid, signal.SIGABRT)
            proc.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass

    def _append(self, proc: subprocess.Popen, text: str) -> None:
        with open(self._log(proc), 'a', encoding='utf-8') as fh:
            fh.write(text)

    def kill(self, proc: subprocess.Popen, timeout: float = 10.0) -> int | None:
        """SIGKILL ``proc``'s process group, as a crash would, and remove the Fast DDS files
        it leaves (looked up while it still holds them: nothing tells afterwards)."""
        held = rosenv.held_shm_files(proc.pid)
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        status = proc.wait(timeout)
        self.killed_files.update(held)
        rosenv.clean_shm(held)
        return status

    def stop_all(self) -> list[int | None]:
        """Stop every process (the last started first); their exit codes, in start order."""
        # rosenv.stop removes what a process it had to SIGKILL left and no live process holds.
        # The test's other participants may still have mapped some of it (the killed one's
        # segment, its ports): once all are stopped, those files are nobody's and go too.
        codes = []
        for proc, _ in reversed(self.procs):
            held = rosenv.held_shm_files(proc.pid) if proc.poll() is None else {}
            codes.append(rosenv.stop(proc))
            if codes[-1] in (-signal.SIGKILL, -signal.SIGABRT):
                self.killed_files.update(held)
        rosenv.clean_shm(self.killed_files)
        return codes[::-1]


def native_stacks(pids: list[int], timeout: float = 60.0) -> str:
    """Every thread's native stack of each of ``pids`` (gdb in batch mode, bounded by
    ``timeout`` s in all), or a line saying why there are none."""
    gdb = shutil.which('gdb')
    if gdb is None:
        return '\n[native stacks: no gdb on PATH]\n'
    out = []
    deadline = time.monotonic() + timeout
    for pid in pids:
        left = deadline - time.monotonic()
        if left <= 0:
            out.append(f'\n[native stacks of {pid}: no time left]\n')
            continue
        try:
            run = subprocess.run([gdb, '-batch', '-nx', '-p', str(pid),
                                  '-ex', 'thread apply all bt'],
                                 capture_output=True, text=True, timeout=left)
            # Only the threads and frames: gdb's chatter about symbols says nothing here.
            frames = [line[:200] for line in run.stdout.splitlines()
                      if line.startswith(('Thread ', '#'))]
            out.append(f'\n[native stacks of {pid}]\n' + '\n'.join(frames) + '\n')
        except subprocess.TimeoutExpired:
            out.append(f'\n[native stacks of {pid}: gdb took over {left:.0f} s]\n')
    return ''.join(out)
