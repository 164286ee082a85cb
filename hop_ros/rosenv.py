"""The environment every ROS process of ours runs in, and how we start and stop such processes.

No rclpy import here: the suite runner, the tests and the benchmarks use it before any ROS
library is loaded.

Rules it enforces (see the README): DDS stays on loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE``
defaults to ``LOCALHOST``), every run has its own ``ROS_DOMAIN_ID`` unless the user set one, Fast
DDS is the only RMW shipped as wheels (a stray ``RMW_IMPLEMENTATION`` makes ``rclpy.init`` exit
the process with status 102, so it is dropped unless it names Fast DDS), and children are started
with this interpreter so the wheels' library path travels with their bootstrap flag.
"""

from __future__ import annotations

import glob
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence

FASTRTPS = 'rmw_fastrtps_cpp'
# Set (to 1) by a runner that gives its child a pipe as standard input and holds the other end:
# when the runner dies, even by SIGKILL, the pipe reaches end-of-file and the child stops too
# (hop_ros.nodes.common.exit_with_parent).
PARENT_PIPE_ENV = 'HOP_ROS_STDIN_FROM_PARENT'
# Domain ids whose Fast DDS ports stay valid (0..232); 0 is avoided so a user's default graph is
# never joined by accident.
DOMAIN_RANGE = (1, 232)


def pick_domain_id(rng: random.Random | None = None) -> int:
    """A random domain id in DOMAIN_RANGE (runs started side by side almost never collide)."""
    rng = rng or random.Random()
    return rng.randint(*DOMAIN_RANGE)


def ros_env(domain_id: int | None = None, base: Mapping[str, str] | None = None,
            override: bool = False) -> dict[str, str]:
    """A copy of ``base`` (default: ``os.environ``) made safe for a ROS child process.

    ``domain_id``: used when the environment has none, or always when ``override`` is true.
    """
    env = dict(os.environ if base is None else base)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if override or 'ROS_DOMAIN_ID' not in env:
        env['ROS_DOMAIN_ID'] = str(pick_domain_id() if domain_id is None else int(domain_id))
    if env.get('RMW_IMPLEMENTATION', FASTRTPS) != FASTRTPS:
        del env['RMW_IMPLEMENTATION']
    # Unbuffered output so a child's log lines reach us before it is stopped.
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def apply_ros_defaults(domain_id: int | None = None) -> dict[str, str]:
    """Put ros_env()'s defaults into this process's own environment (before rclpy loads)."""
    env = ros_env(domain_id)
    for key in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID'):
        os.environ[key] = env[key]
    if 'RMW_IMPLEMENTATION' not in env:
        os.environ.pop('RMW_IMPLEMENTATION', None)
    return env


def node_command(module: str, args: Sequence[str] = ()) -> list[str]:
    """The command that runs ``python -m <module>`` with this interpreter."""
    return [sys.executable, '-m', module, *args]


def start(cmd: Sequence[str], env: Mapping[str, str], **popen_kwargs) -> subprocess.Popen:
    """Start a child in its own process group, so it can be signalled without touching us."""
    return subprocess.Popen(list(cmd), env=dict(env), start_new_session=True, **popen_kwargs)


def stop(proc: subprocess.Popen, sigint_timeout: float = 5.0, sigterm_timeout: float = 3.0,
         kill_timeout: float = 3.0) -> int | None:
    """Stop ``proc`` and its process group with SIGINT, escalating to SIGTERM then SIGKILL.

    ``proc`` must lead its own group (:func:`start` does that). The whole group is signalled, as
    Ctrl-C in a terminal does: a wrapper such as ``ros2 run`` forwards nothing and waits for the
    node it started, which must get the signal itself. Returns ``proc``'s exit code (None if even
    SIGKILL did not reap it within kill_timeout). Before each escalation the Fast DDS
    shared-memory files the group holds are noted; the participant segments it leaves behind
    are removed (:func:`clean_shm`).
    """
    return stop_all([proc], sigint_timeout, sigterm_timeout, kill_timeout)[0]


def stop_all(procs: Sequence[subprocess.Popen], sigint_timeout: float = 5.0,
             sigterm_timeout: float = 3.0, kill_timeout: float = 3.0,
             first: int | Sequence[int] = signal.SIGINT) -> list[int | None]:
    """:func:`stop` for several processes at once: each step signals every group that is left
    (in the given order), then waits for all of them, so stopping N takes as long as the slowest
    one, not the sum. ``first`` (one signal, or one per process) is where a process enters the
    escalation: ``signal.SIGTERM`` skips SIGINT, for a process that may still be starting, which
    SIGINT would interrupt with a KeyboardInterrupt traceback mid-import."""
    steps = ((signal.SIGINT, sigint_timeout), (signal.SIGTERM, sigterm_timeout),
             (signal.SIGKILL, kill_timeout))
    order = [s for s, _ in steps]
    firsts = [first] * len(procs) if isinstance(first, int) else list(first)
    entry = {id(p): order.index(f) for p, f in zip(procs, firsts, strict=True)}
    left = list(procs)
    held: dict[str, tuple[int, int]] = {}
    for i in range(min(entry.values(), default=len(steps)), len(steps)):
        timeout = steps[i][1]
        signals = {id(p): order[max(i, entry[id(p)])] for p in left}
        # After death nothing tells whose files they were: look while they still hold them.
        for proc in left:
            if signals[id(proc)] != signal.SIGINT:
                held.update(held_shm_files(proc.pid))
        left = [p for p in left if _signal_group(p, signals[id(p)])]
        deadline = time.monotonic() + timeout
        for proc in left:
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        # A group is done when its leader exited and no member that ignored the signal is left.
        for proc in left:
            if proc.poll() is not None and _group_alive(proc.pid):
                _wait_group(proc.pid, max(0.0, deadline - time.monotonic()))
        left = [p for p in left if p.poll() is None or _group_alive(p.pid)]
        if not left:
            break
    if held:
        clean_shm(held)
    return [p.poll() for p in procs]


def _signal_group(proc: subprocess.Popen, sig: int) -> bool:
    """Send ``sig`` to ``proc``'s process group; False if nothing of it is left."""
    try:
        os.killpg(proc.pid, sig)
        return True
    except ProcessLookupError:
        return proc.poll() is None and _send(proc, sig)
    except PermissionError:
        return _send(proc, sig)


def _send(proc: subprocess.Popen, sig: int) -> bool:
    try:
        proc.send_signal(sig)
        return True
    except ProcessLookupError:
        return False


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    # Members that already exited but are not reaped yet (zombies) do not count.
    return any(alive(pid) for pid in group_members(pgid))


def _wait_group(pgid: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while _group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.02)


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (an exited process its parent has not reaped yet does not)."""
    return process_state(pid) not in ('Z', 'X', None)


def group_members(pgid: int) -> list[int]:
    """PIDs of the live processes in process group ``pgid`` (from /proc)."""
    members = []
    for stat in glob.glob('/proc/[0-9]*/stat'):
        try:
            with open(stat, encoding='utf-8', errors='replace') as fh:
                fields = fh.read().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 2 and fields[2] == str(pgid):
            members.append(int(stat.split('/')[2]))
    return members


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (children, grandchildren, ...), from /proc."""
    parents: dict[int, list[int]] = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            parent = _parent(int(entry))
            if parent is not None:
                parents.setdefault(parent, []).append(int(entry))
    found, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _parent(pid: int) -> int | None:
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8', errors='replace') as fh:
            return int(fh.read().rsplit(')', 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return None


def process_state(pid: int) -> str | None:
    """The state letter of process ``pid`` (R, S, Z, ...) from /proc, None if there is none."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8', errors='replace') as fh:
            return fh.read().rsplit(')', 1)[1].split()[0]
    except (OSError, IndexError):
        return None


# The names Fast DDS gives its segments, port files and their lock files in /dev/shm: fastdds_*
# from Fast DDS 3 (Kilted), fastrtps_* from Fast DDS 2 (Jazzy); sem.* are their port mutexes.
SHM_PREFIXES = ('/dev/shm/fastdds_', '/dev/shm/fastrtps_', '/dev/shm/fast_datasharing',
                '/dev/shm/sem.fastdds_', '/dev/shm/sem.fastrtps_')


def held_shm_files(pgid: int | None = None,
                   prefixes: tuple[str, ...] = SHM_PREFIXES) -> dict[str, tuple[int, int]]:
    """The Fast DDS files in /dev/shm that the live members of process group ``pgid`` (None:
    every process we can see) map or hold open: {path: (st_dev, st_ino)}.

    Fast DDS names carry no PID, so this is how to tell a process's files: its participant
    segment, the ports it listens on (each with an ``_el`` lock file it keeps open) and the
    ports and segments of others it talks to (mapped). Take it before the process dies.
    ``prefixes``: the paths that count.
    """
    pids = (group_members(pgid) if pgid is not None
            else [int(d) for d in os.listdir('/proc') if d.isdigit()])
    files: dict[str, tuple[int, int]] = {}
    for pid in pids:
        try:
            with open(f'/proc/{pid}/maps', encoding='utf-8', errors='replace') as fh:
                lines = fh.read().splitlines()
            fds = os.listdir(f'/proc/{pid}/fd')
        except OSError:   # gone, or not ours to read
            continue
        for line in lines:
            # address perms offset major:minor inode path
            fields = line.split(maxsplit=5)
            if len(fields) == 6 and fields[5].startswith(prefixes):
                major, minor = (int(x, 16) for x in fields[3].split(':'))
                files[fields[5]] = (os.makedev(major, minor), int(fields[4]))
        for fd in fds:
            try:
                target = os.readlink(f'/proc/{pid}/fd/{fd}')
                if target.startswith(prefixes):
                    st = os.stat(f'/proc/{pid}/fd/{fd}')   # the open file, even if unlinked
                    files[target] = (st.st_dev, st.st_ino)
            except OSError:
                continue
    return files


def participant_segments(pid: int) -> set[str]:
    """The shared-memory segments of the Fast DDS participants that process ``pid`` owns: those
    whose ``_el`` lock file it holds open (peers only map a segment). A participant destroyed
    cleanly removes its segment; one killed leaves it."""
    found = set()
    try:
        fds = os.listdir(f'/proc/{pid}/fd')
    except OSError:
        return found
    for fd in fds:
        try:
            target = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:
            continue
        if _is_fastdds(target) and target.endswith('_el') and not is_port_file(target):
            found.add(target[:-len('_el')])
    return found


def clean_shm(files: Mapping[str, tuple[int, int]]) -> list[str]:
    """Remove the participant segments among ``files`` (:func:`held_shm_files` of a group taken
    before it was killed) that the killed processes left: still the same file (not one made
    anew under that name), ours, and mapped or held open by no live process -- so a file
    another participant uses, or anybody else's, is never touched. Segments of a dead process
    are otherwise only reclaimed by ``fastdds shm clean`` (which needs psutil). Ports are left
    to Fast DDS (:func:`is_port_file`). Returns the paths it removed.
    """
    in_use = set(held_shm_files().values())
    removed = []
    # Segments before their lock files, as Fast DDS itself removes them.
    for path in sorted(files, key=lambda p: p.endswith('_el')):
        if is_port_file(path):
            continue
        ident = files[path]
        try:
            st = os.stat(path)
        except OSError:
            continue   # the process removed it itself
        if (st.st_dev, st.st_ino) != tuple(ident) or st.st_uid != os.getuid() or ident in in_use:
            continue
        try:
            os.unlink(path)
            removed.append(path)
        except OSError:
            pass
    return removed


# [s] How long a port's file may be empty before its creator counts as dead: a creator sizes
# the file right after creating it.
EMPTY_PORT_AGE = 2.0


def remove_empty_ports(shm_dir: str = '/dev/shm') -> list[str]:
    """Remove the empty Fast DDS port files that no process holds; returns their paths.

    A participant killed between creating a port's file and sizing it leaves the file empty.
    Every later participant that takes that port number (a participant id in a domain) then
    waits for it to be initialised, forever, inside boost::interprocess, holding the GIL:
    ``rclpy.init``/``Node()`` never returns, and SIGTERM is never handled. A stress round's
    simulator hung so, in ``SharedMemGlobal::open_port_internal``, on an empty port file
    left 40 minutes before. A creator holds its file open from the start, so an empty one
    that nobody holds, older than EMPTY_PORT_AGE, has no creator left. Called before each of
    our processes makes its participant.
    """
    now = time.time()
    candidates = {}
    try:
        names = os.listdir(shm_dir)
    except OSError:
        return []
    for name in names:
        if not name.startswith(('fastdds_port', 'fastrtps_port')) or name.endswith('_el'):
            continue
        path = os.path.join(shm_dir, name)
        try:
            st = os.stat(path)
        except OSError:
            continue
        if st.st_size == 0 and st.st_uid == os.getuid() and now - st.st_mtime > EMPTY_PORT_AGE:
            candidates[path] = (st.st_dev, st.st_ino)
    if not candidates:
        return []
    in_use = set(held_shm_files(prefixes=(shm_dir.rstrip('/') + '/',)).values())
    removed = []
    for path, ident in candidates.items():
        try:
            st = os.stat(path)
            if (st.st_dev, st.st_ino) == ident and st.st_size == 0 and ident not in in_use:
                os.unlink(path)
                removed.append(path)
        except OSError:
            continue
    return removed


def is_port_file(path: str) -> bool:
    """A Fast DDS port (its segment, its listeners' lock, its mutex), not a participant's own
    segment. A port is named by its number, which the next participant to take that number
    (in any domain) opens again: Fast DDS replaces a dead listener's port itself, holding the
    port's mutex. A removal from outside cannot take that mutex, and a port opened between
    our look at who holds it and the removal would go deaf: likely what a CI run showed, a
    recorder that did not discover a writer in 30 s beside a test that removed a killed
    runner's ports (not shown)."""
    name = os.path.basename(path)
    return name.startswith('sem.') or '_port' in name


def _is_fastdds(path: str) -> bool:
    return path.startswith(SHM_PREFIXES)
