"""Fast DDS shared-memory files after a SIGKILL (issue 9, row 13).

A participant that has to be killed leaves its segments and port files in /dev/shm; rosenv.stop
removes its segments. It must remove only what the killed process group left: never a file
another participant (live, or not ours at all) made, and never a port, which the next
participant to take its number opens again and which Fast DDS replaces itself under the port's
lock. Fast DDS file names carry no PID, so rosenv snapshots what the group maps and holds open
before it escalates, and removes, after the death, those of its segments that are still the
same file and that no live process holds.
"""

from __future__ import annotations

import os
import signal
import textwrap
import time
import uuid

import pytest

pytest.importorskip('rclpy')
# A participant SIGKILLed while it talks can leave ports whose locks stall, for a while, the
# participants that come next on the machine (on Jazzy a new one did not get ready within
# 30 s, and a peer crashed): never beside another test, and after all the others.
pytestmark = [pytest.mark.serial, pytest.mark.kills_participants]

from hop_ros import rosenv  # noqa: E402

# A participant that ignores SIGINT and SIGTERM, as a hung node does: only SIGKILL ends it.
# With 'polite' it ends on SIGINT like our nodes, destroying its participant.
HUNG_NODE = textwrap.dedent('''
    import signal, sys, time
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(sys.argv[1])
    pub = node.create_publisher(Float64, 'hung/value', 10)
    sub = node.create_subscription(Float64, 'hung/value', lambda m: None, 10)
    stop = []
    if sys.argv[2:] == ['polite']:
        # A flag, not KeyboardInterrupt: one raised inside spin_once can crash the process.
        signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    else:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
    print('ready', flush=True)
    end = time.monotonic() + 120          # bounded even if nobody stops it
    while time.monotonic() < end and not stop:
        pub.publish(Float64(data=1.0))
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.shutdown()
''')


def held(pids=None) -> dict[str, tuple[int, int]]:
    """{path: (st_dev, st_ino)} of the Fast DDS files in /dev/shm the given processes (default:
    every process) map or hold open, read from /proc here so as not to trust the code tested."""
    pids = [int(p) for p in os.listdir('/proc') if p.isdigit()] if pids is None else pids
    files = {}
    for pid in pids:
        try:
            with open(f'/proc/{pid}/maps', encoding='utf-8', errors='replace') as fh:
                lines = fh.read().splitlines()
            fds = os.listdir(f'/proc/{pid}/fd')
        except OSError:
            continue
        for line in lines:
            fields = line.split(maxsplit=5)
            if len(fields) == 6 and fields[5].startswith(rosenv.SHM_PREFIXES):
                major, minor = (int(x, 16) for x in fields[3].split(':'))
                files[fields[5]] = (os.makedev(major, minor), int(fields[4]))
        for fd in fds:
            try:
                target = os.readlink(f'/proc/{pid}/fd/{fd}')
                st = os.stat(f'/proc/{pid}/fd/{fd}')
            except OSError:
                continue
            if target.startswith(rosenv.SHM_PREFIXES):
                files[target] = (st.st_dev, st.st_ino)
    return files


def wait_for(predicate, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def same_file(path: str, ident) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    return (st.st_dev, st.st_ino) == ident


def is_port(path: str) -> bool:
    """A port's segment, lock or mutex: shared by number, never ours to remove."""
    name = os.path.basename(path)
    return name.startswith('sem.') or 'port' in name


def own_segments(pid) -> set[str]:
    """A participant keeps the lock file of its own segment open; peers only map the segment."""
    files = held([pid])
    return {p for p in files if p + '_el' in files and not is_port(p)}


def segments_left(files) -> set[str]:
    """Those of ``files`` ({path: ident}) still there as the same file, ports aside."""
    return {p for p, ident in files.items() if same_file(p, ident) and not is_port(p)}


@pytest.fixture
def unrelated_files():
    """Fast DDS-named files that no process holds and that are old: someone else's leftovers
    (another user's, another run's). Not ours to remove."""
    tag = uuid.uuid4().hex[:16]
    paths = [f'/dev/shm/{family}_hoptest_{tag}{suffix}' for family in ('fastdds', 'fastrtps')
             for suffix in ('', '_el')]
    for path in paths:
        with open(path, 'wb') as fh:
            fh.write(b'\0' * 64)
        old = time.time() - 3600
        os.utime(path, (old, old))
    yield paths
    for path in paths:
        if os.path.exists(path):
            os.unlink(path)


def test_sigkill_cleanup_removes_only_what_the_killed_group_left(spawn, tmp_path, python,
                                                                 unrelated_files):
    script = tmp_path / 'hung.py'
    script.write_text(HUNG_NODE, encoding='utf-8')
    live = spawn([python, str(script), 'live_one'], name='live')
    hung = spawn([python, str(script), 'hung_one'], name='hung')
    assert wait_for(lambda: 'ready' in spawn.output(live) and 'ready' in spawn.output(hung))
    # Both participants have mapped their segments and ports (and found each other).
    assert wait_for(lambda: len(held([live.pid])) >= 3 and len(held([hung.pid])) >= 3)
    live_files = held([live.pid])
    hung_files = held([hung.pid])

    # rosenv.stop's last step, SIGKILL, taken step by step: so that what rosenv removed can be
    # told from what Fast DDS itself does to a port whose listener died holding its lock (it
    # may replace that file, which would look like a removal here).
    snapshot = rosenv.held_shm_files(hung.pid)
    assert set(hung_files) <= set(snapshot)
    own = own_segments(hung.pid)
    assert own, sorted(hung_files)
    os.killpg(hung.pid, signal.SIGKILL)
    assert hung.wait(10) == -9
    removed = rosenv.clean_shm(snapshot)

    for path in unrelated_files:
        assert os.path.exists(path), f'{path}: an unheld file of nobody we know was removed'
    assert not set(removed) & set(live_files), 'a file of the live participant was removed'
    assert not [p for p in removed if is_port(p)], f'a port was removed: {sorted(removed)}'
    held_now = held()
    left = segments_left(hung_files)
    assert left <= set(held_now), f'the killed node left {sorted(left - set(held_now))}'
    # Its own segment's lock (open only in the owner) is gone; the live peer maps the segment.
    assert not [s for s in own if same_file(s + '_el', hung_files[s + '_el'])], sorted(removed)
    assert live.poll() is None


def test_spawner_kill_cleans_up_the_same_way(spawn, tmp_path, python, unrelated_files):
    """The tests' own SIGKILL (spawn.kill) snapshots the group first, as rosenv.stop does."""
    script = tmp_path / 'hung.py'
    script.write_text(HUNG_NODE, encoding='utf-8')
    hung = spawn([python, str(script), 'hung_two'], name='hung')
    assert wait_for(lambda: len(held([hung.pid])) >= 3)
    hung_files = held([hung.pid])
    own = own_segments(hung.pid)
    assert own, sorted(hung_files)
    assert spawn.kill(hung) == -9
    held_now = held()
    left = segments_left(hung_files)
    assert left <= set(held_now), f'the killed node left {sorted(left - set(held_now))}'
    # Alone, nothing maps its segment: the segment and its lock are gone.
    assert not [p for s in own for p in (s, s + '_el') if same_file(p, hung_files[p])]
    assert all(os.path.exists(p) for p in unrelated_files)


def test_teardown_removes_what_a_killed_node_left_once_its_peers_are_gone(spawn, tmp_path,
                                                                         python):
    """A peer maps the killed participant's segment, so it stays while the peer lives; the
    spawner's teardown removes it once every process of the test is stopped (the peer cleanly:
    it unmaps, but leaves, what is not its own)."""
    script = tmp_path / 'hung.py'
    script.write_text(HUNG_NODE, encoding='utf-8')
    inner = type(spawn)(spawn.env, tmp_path)   # a second spawner, torn down inside the test
    try:
        peer = inner([python, str(script), 'peer', 'polite'], name='peer')
        hung = inner([python, str(script), 'hung_three'], name='hung')
        assert wait_for(lambda: 'ready' in inner.output(peer) and 'ready' in inner.output(hung))

        # The peer has found it: it maps the hung participant's own segment.
        assert wait_for(lambda: own_segments(hung.pid) and own_segments(hung.pid)
                        <= set(held([peer.pid])))
        hung_files = held([hung.pid])
        own = own_segments(hung.pid)
        assert inner.kill(hung) == -9
        assert segments_left(hung_files), 'nothing of it was still mapped by the peer'
    finally:
        inner.stop_all()
    left = segments_left(hung_files)
    assert left <= set(held()), f'the killed node left {sorted(left - set(held()))}'
    assert not [s for s in own if same_file(s, hung_files[s])], sorted(left)
    assert peer.returncode == 0, inner.output(peer)   # it stopped on SIGINT: the sweep came after
