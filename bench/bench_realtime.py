"""Realtime at 1 kHz: late steps and reply latency, our loop and a foreign one (issue 8).

Part 1, the suite in realtime (M[hill,hill], committed pattern, perturbations every 3 apexes):
multi-process and composed, EventsExecutor and SingleThreadedExecutor, idle and with one core
kept busy; per run the late-step fraction, the largest lateness, slips, the reply latency
(state published -> answer received, the simulator's own histogram) and live S against the
offline sampled S.

Part 2, a foreign loop: a separate driver process publishes a synthetic hopping state stream on
``hopper/state`` at 1 kHz of wall time (as a robot driver would) to one actuator process and
measures, per state, the time from the state's stamp (the driver's clock) to the force received,
for ``--foreign-seconds`` (60): p50 / p99 / p99.9 / max, and missed deadlines (no answer before
the next state is due). Idle and with one core busy.

Part 3, what one step of the loop costs (in process, no DDS partner needed): building a
JointState vs reusing one, publishing a state and a /clock, a throttled log call.

    .venv/bin/python bench/bench_realtime.py [--hops 24] [--foreign-seconds 60] [--quick]

Every process runs in its own ROS domain on loopback, bounded in time; nothing is left running.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _runs import ROOT, bench_env, cpu_hog, run_suite  # noqa: E402

GOALS = ('goals: multi-process idle <= 0.5 % late, reply p99 <= 500 us, |S - S_offline| <= 0.03; '
         'late steps wait up to 5 ms (--max-wait), held ones use the last force')


def us(x) -> str:
    return '   n/a' if x is None else f'{x * 1e6:6.0f}'


def suite_part(hops: int, timeout: float, workdir: Path) -> None:
    print(f'\n[1] hop-ros suite --mode realtime --hops {hops} (1 kHz), {GOALS}')
    print(f'  {"load":6s} {"layout":13s} {"executor":8s} {"late":>12s} {"held":>5s} '
          f'{"max late":>9s} {"slips":>5s} {"p50":>6s} {"p99":>6s} {"p99.9":>6s} {"max":>6s} [us]  '
          f'{"S live":>7s} {"S offl":>7s}  status')
    for hogged in (False, True):
        with cpu_hog(hogged):
            for composed in (False, True):
                for executor in ('events', 'single'):
                    s = run_suite(['--mode', 'realtime', '--hops', str(hops),
                                   '--perturb-every', '3', '--executor', executor]
                                  + (['--composed'] if composed else []), workdir, timeout)
                    lat = s.get('reply_latency_s') or {}
                    steps, late = s.get('steps') or 0, s.get('late_steps') or 0
                    off = (s.get('offline') or {}).get('sampled', {}).get('S')
                    live = s.get('S')
                    print(f'  {"1 hog" if hogged else "idle":6s} '
                          f'{"composed" if composed else "multi-process":13s} {executor:8s} '
                          f'{late:5d}/{steps:6d} {s.get("held_steps") or 0:5d} '
                          f'{s.get("max_late_s") or 0:9.4f} '
                          f'{s.get("slips") or 0:5d} {us(lat.get("p50"))} {us(lat.get("p99"))} '
                          f'{us(lat.get("p99.9"))} {us(lat.get("max"))}       '
                          f'{"   n/a" if live is None else f"{live:7.4f}"} '
                          f'{"   n/a" if off is None else f"{off:7.4f}"}  {s.get("status")}',
                          flush=True)


DRIVER = r'''
import math, sys, time
import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from hop_ros.interfaces import COMMAND_QOS, FORCE_TOPIC, STATE_QOS, STATE_TOPIC
from hop_ros.nodes.common import profile
seconds, period = float(sys.argv[1]), 1e-3
rclpy.init()
node = rclpy.create_node('robot_driver')
sent = {}
lat = []
msg = JointState(name=['hopper'], position=[0.0], velocity=[0.0], effort=[0.0])
pub = node.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
state = {'k': 0, 't0': None, 'missed': 0, 'answered': set()}
def on_force(m):
    k = m.header.stamp.sec * 1000000000 + m.header.stamp.nanosec
    t = sent.pop(k, None)
    if t is not None:
        now = time.monotonic()
        lat.append(now - t)
        state['answered'].add(k // 1000000)
node.create_subscription(JointState, FORCE_TOPIC, on_force, profile(COMMAND_QOS))
def tick():
    now = time.monotonic()
    if state['t0'] is None:
        if pub.get_subscription_count() < 1 or node.count_publishers(FORCE_TOPIC) < 1:
            return
        state['t0'] = now
    k = state['k']
    if k and (k - 1) not in state['answered']:
        state['missed'] += 1      # the previous state's answer did not come before this one
    state['answered'].discard(k - 1)
    # A hop of 10 cm at 2 Hz: the kind of state a leg in contact and in flight produces.
    t = k * period
    phase = (t % 0.5) / 0.5
    msg.position[0] = 1.0 + 0.1 * math.sin(2 * math.pi * phase)
    msg.velocity[0] = 0.1 * 2 * math.pi / 0.5 * math.cos(2 * math.pi * phase)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1000000, 1000000000)
    sent[k * 1000000] = time.monotonic()
    pub.publish(msg)
    state['k'] = k + 1
    if t >= seconds:
        raise SystemExit
node.create_timer(period, tick)
ex = EventsExecutor()
ex.add_node(node)
try:
    while True:
        ex.spin_once(timeout_sec=0.1)
except SystemExit:
    pass
a = np.array(lat)
q = np.percentile(a, [50, 99, 99.9]) if a.size else [float('nan')] * 3
wall = time.monotonic() - state['t0']
print(f'RESULT {state["k"]} {a.size} {state["missed"]} {q[0]} {q[1]} {q[2]} '
      f'{a.max() if a.size else float("nan")} {wall}')
'''


ECHO = r'''
import rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from hop_ros.interfaces import COMMAND_QOS, FORCE_TOPIC, STATE_QOS, STATE_TOPIC
from hop_ros.nodes.common import profile
rclpy.init()
node = rclpy.create_node('echo')
pub = node.create_publisher(JointState, FORCE_TOPIC, profile(COMMAND_QOS))
node.create_subscription(JointState, STATE_TOPIC, pub.publish, profile(STATE_QOS))
ex = EventsExecutor()
ex.add_node(node)
while True:
    ex.spin_once(timeout_sec=0.5)
'''


def foreign_part(seconds: float) -> None:
    print(f'\n[2] foreign loop: a driver process streams hopper/state at 1 kHz for {seconds:g} s '
          f'to an actuator process (state stamp -> force received)')
    print('  against the actuator, and against a bare rclpy node that echoes each state (the floor')
    print('  of a Python round trip on this machine, measured side by side)')
    print(f'  {"load":6s} {"answered by":12s} {"states":>7s} {"answers":>7s} {"missed":>7s} '
          f'{"p50":>6s} {"p99":>6s} {"p99.9":>6s} {"max":>6s} [us]  rate')
    answerers = {
        'actuator': [sys.executable, '-m', 'hop_ros.nodes.actuator', '--ros-args', '-p',
                     'activation_source:=latest', '-p', 'initial_activation:=1.0'],
        'bare echo': [sys.executable, '-c', ECHO],
    }
    for hogged, who in ((h, w) for h in (False, True) for w in answerers):
        env = bench_env()
        with cpu_hog(hogged):
            actuator = subprocess.Popen(
                answerers[who], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True, cwd=ROOT)
            try:
                out = subprocess.run([sys.executable, '-c', DRIVER, str(seconds)], env=env,
                                     capture_output=True, text=True, timeout=seconds + 60,
                                     cwd=ROOT)
            finally:
                from hop_ros import rosenv
                rosenv.stop(actuator)
        load = '1 hog' if hogged else 'idle'
        line = next((x for x in out.stdout.splitlines() if x.startswith('RESULT')), None)
        if line is None:
            print(f'  {load:6s} {who:12s} driver failed: {out.stderr[-300:]}')
            continue
        k, n, missed, p50, p99, p999, mx, wall = line.split()[1:]
        print(f'  {load:6s} {who:12s} {int(k):7d} {int(n):7d} {int(missed):7d} '
              f'{us(float(p50))} {us(float(p99))} {us(float(p999))} {us(float(mx))}       '
              f'{int(k) / float(wall):.0f}/s', flush=True)


def cost_part(repeats: int = 20000) -> None:
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from hop_ros.interfaces import CLOCK_TOPIC, STATE_QOS, STATE_TOPIC
    from hop_ros.nodes.common import profile

    print(f'\n[3] what a step of the simulator spends (in process, {repeats} each, median of 5)')
    os.environ.update(bench_env())
    rclpy.init()
    node = rclpy.create_node('cost_probe')
    state_pub = node.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
    clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, profile(STATE_QOS))
    # A listener in the same process makes the publishes real (matched, serialised, sent).
    node.create_subscription(JointState, STATE_TOPIC, lambda m: None, profile(STATE_QOS))
    node.create_subscription(Clock, CLOCK_TOPIC, lambda m: None, profile(STATE_QOS))
    reused = JointState(name=['hopper'], position=[0.0], velocity=[0.0], effort=[0.0])
    clock = Clock()
    logger = node.get_logger()

    def timed(fn) -> float:
        runs = []
        for _ in range(5):
            t = time.perf_counter()
            for i in range(repeats):
                fn(i)
            runs.append((time.perf_counter() - t) / repeats)
        return statistics.median(runs)

    def fresh(i):
        JointState(name=['hopper'], position=[1.0], velocity=[0.0], effort=[0.0])

    def fill(i):
        reused.header.stamp.sec, reused.header.stamp.nanosec = 0, i
        reused.position[0] = 1.0

    rows = [
        ('build a fresh JointState', timed(fresh)),
        ('fill the reused JointState', timed(fill)),
        ('publish hopper/state (JointState)', timed(lambda i: state_pub.publish(reused))),
        ('publish /clock', timed(lambda i: clock_pub.publish(clock))),
        ('throttled log call (suppressed)', timed(
            lambda i: logger.warning('late', throttle_duration_sec=2.0))),
    ]
    for what, seconds in rows:
        print(f'  {what:38s} {seconds * 1e6:7.2f} us')
    node.destroy_node()
    rclpy.shutdown()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hops', type=int, default=24)
    parser.add_argument('--foreign-seconds', type=float, default=60.0)
    parser.add_argument('--timeout', type=float, default=120.0, help='bound of one suite run')
    parser.add_argument('--quick', action='store_true', help='12 hops, 10 s foreign loop')
    parser.add_argument('--part', type=int, choices=(1, 2, 3), action='append',
                        help='run only these parts (repeatable)')
    args = parser.parse_args(argv)
    if args.quick:
        args.hops, args.foreign_seconds = 12, 10.0
    parts = set(args.part or (1, 2, 3))
    print(f'realtime 1 kHz, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f} at start')
    with tempfile.TemporaryDirectory(prefix='bench_realtime_') as tmp:
        if 1 in parts:
            suite_part(args.hops, args.timeout, Path(tmp))
    if 2 in parts:
        foreign_part(args.foreign_seconds)
    if 3 in parts:
        cost_part()
    return 0


if __name__ == '__main__':
    sys.exit(main())
