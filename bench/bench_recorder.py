"""Recorder throughput and memory: a JointState publisher floods, the recorder must keep up.

    python bench/bench_recorder.py [--rates 5000 10000 15000 20000 0] [--seconds 5]
                                   [--memory-seconds 60] [--memory-rate 5000]

For each rate (messages/s; 0 = as fast as one Python publisher can), a fresh recorder process
records ``/bench/state`` from a publisher process (reliable; KEEP_LAST 1000, then KEEP_ALL,
see ``--depths``) for ``--seconds``; the
publisher waits for its messages to be acknowledged, the recorder is stopped with SIGINT, and
the bag's count is compared with what was published (loss). Throughput is recorded messages
over the span of their receive times. Then one long recording at ``--memory-rate`` samples the
recorder's RSS every second (memory must stay flat). Each run has its own ROS domain.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hop_ros import rosenv  # noqa: E402

TOPIC = '/bench/state'


def publisher(rate: float, seconds: float, depth: int) -> None:
    """Child process: publish JointState at ``rate`` (0 = flat out), print the count as JSON.

    depth: the reliable writer's KEEP_LAST history (0 = KEEP_ALL). With KEEP_LAST a subscriber
    that falls further behind than ``depth`` messages loses the oldest ones at the writer, which
    no subscriber can prevent; with KEEP_ALL the writer waits for it instead (backpressure).
    """
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('bench_pub')
    qos = (QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1) if depth == 0
           else QoSProfile(depth=depth))
    pub = node.create_publisher(JointState, TOPIC, qos)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    msg = JointState(name=['y', 'ydot', 'f'], position=[1.0, 2.0, 3.0], velocity=[0.0] * 3,
                     effort=[0.0] * 3)
    from rclpy.subscription import RCLError  # the C extension's error, re-exported there
    sent = failures = 0
    t0 = time.monotonic()
    end = t0 + seconds
    while True:
        now = time.monotonic()
        if now >= end:
            break
        due = int((now - t0) * rate) + 1 if rate else sent + 100
        while sent < due:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(sent, 1_000_000_000)
            try:
                pub.publish(msg)
            except RCLError:
                # Fast DDS refuses a write when the reliable history is full of unacknowledged
                # samples: that is backpressure, not loss; retry the same message.
                failures += 1
                time.sleep(0.0005)
                continue
            sent += 1
        if rate:
            time.sleep(0.0005)
    elapsed = time.monotonic() - t0
    acked = pub.wait_for_all_acked(Duration(seconds=30))
    print(json.dumps({'sent': sent, 'elapsed': elapsed, 'acked': acked,
                      'publish_refusals': failures}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


def _rss_kib(pid: int) -> int:
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


def run(rate: float, seconds: float, workdir: Path, sample_memory: bool = False,
        recorder_args: list[str] = (), depth: int = 1000) -> dict:
    from hop_ros.bag.reader import read_bag
    env = rosenv.ros_env(rosenv.pick_domain_id(), override=True)
    env['PYTHONPATH'] = str(ROOT)
    bag = workdir / f'bag_{int(rate)}_{int(seconds)}_{time.monotonic_ns()}'
    rec = rosenv.start([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(bag),
                        '--topics', TOPIC, *recorder_args], env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    pub = None
    try:
        pub = rosenv.start([sys.executable, __file__, '--publisher', str(rate), str(seconds),
                            str(depth)],
                           env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        rss = []
        while pub.poll() is None:
            if sample_memory:
                rss.append(_rss_kib(rec.pid))
            time.sleep(1.0 if sample_memory else 0.1)
        lines = pub.stdout.read().strip().splitlines()
        if pub.returncode != 0 or not lines:
            raise SystemExit(f'bench publisher failed (exit status {pub.returncode}, no result)')
        result = json.loads(lines[-1])
        time.sleep(0.3)  # let the last acknowledged messages pass the recorder's callback
        rosenv.stop(rec, sigint_timeout=30)
        times, seen = [], set()
        for m in read_bag(bag):
            times.append(m.log_time_ns)
            seen.add(m.publish_time_ns)  # the header stamp = the message's index
        missing = sorted(set(range(result['sent'])) - seen)
        span = (times[-1] - times[0]) / 1e9 if len(times) > 1 else float('nan')
        out = {'target_rate': rate or 'max',
               'publisher_history': f'keep_last {depth}' if depth else 'keep_all',
               'sent': result['sent'],
               'publish_rate': round(result['sent'] / result['elapsed']),
               'publish_refusals': result['publish_refusals'],
               'recorded': len(times), 'lost': result['sent'] - len(times),
               'lost_index_range': [missing[0], missing[-1]] if missing else None,
               'recorded_rate': round(len(times) / span) if span == span else None,
               'bag_bytes': sum(f.stat().st_size for f in bag.glob('*.mcap'))}
        if rss:
            out.update(rss_kib_first=rss[0], rss_kib_peak=max(rss), rss_kib_last=rss[-1],
                       rss_kib_samples=rss)
        return out
    finally:
        if pub is not None:
            rosenv.stop(pub)
        rosenv.stop(rec)


def main() -> int:
    if len(sys.argv) == 5 and sys.argv[1] == '--publisher':
        publisher(float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[5000, 10000, 15000, 20000, 0])
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--memory-seconds', type=float, default=60.0)
    parser.add_argument('--memory-rate', type=float, default=5000.0)
    parser.add_argument('--depths', type=int, nargs='+', default=[1000, 0],
                        help="publisher histories to run every rate with (0 = KEEP_ALL)")
    parser.add_argument('--recorder-args', nargs='*', default=[],
                        help='extra recorder flags, e.g. --qos-depth 100000')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for depth in args.depths:
            for rate in args.rates:
                print(json.dumps(run(rate, args.seconds, Path(tmp), depth=depth,
                                     recorder_args=args.recorder_args)), flush=True)
            for bag in Path(tmp).iterdir():  # keep the disk use of a long bench small
                shutil.rmtree(bag, ignore_errors=True)
        if args.memory_seconds > 0:
            res = run(args.memory_rate, args.memory_seconds, Path(tmp), sample_memory=True,
                      recorder_args=args.recorder_args, depth=args.depths[0])
            samples = res.pop('rss_kib_samples')
            res['rss_kib_every_10s'] = samples[::10]
            print(json.dumps(res), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
