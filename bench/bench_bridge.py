"""Lockstep real-time factor with the Foxglove bridge: none, idle, a client, a stalled client.

    .venv/bin/python bench/bench_bridge.py [--hops 20] [--rounds 3] [--max-rate 100]

Each run starts the loop's four node processes (simulator, actuator, activation_pattern,
analysis; their config files) in a ROS domain of its own, plus, depending on the setup:

* ``loop``     -- nothing else;
* ``visualizer`` -- the visualizer node (markers and /joint_states at 30 Hz), no bridge;
* ``bridge``   -- the bridge node, no client connected;
* ``client``   -- the bridge and a WebSocket client (this process) subscribed to every channel,
  reading as fast as it can, as the Foxglove app does;
* ``layout``   -- the bridge and a reading client subscribed to the topics of
  config/foxglove/hop_ros.json only (what the app subscribes to with that layout open);
* ``stalled``  -- the bridge and a client subscribed to every channel that never reads (the
  viewer froze: TCP backpressure, the SDK's per-client queue fills and drops).

For each setup, the added process's (bridge or visualizer) CPU time over the run is printed as
a share of one core: its cost, less noisy than the RTF on a shared machine.

The simulator runs ``--hops`` apexes and reports its stepping rate; RTF = sim time / wall time
= steps/s x Ts. The setups alternate within each round so that they share the machine's load
(2 cores, other work); the medians and their ratios to ``loop`` are printed, and for ``client``
the messages it received per topic and per second of wall time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'tests' / 'ros'))

from _foxglove_client import FoxgloveClient  # noqa: E402
from websockets.exceptions import ConnectionClosed  # noqa: E402
from hop_ros import rosenv  # noqa: E402

SETUPS = ('loop', 'visualizer', 'bridge', 'client', 'layout', 'stalled')
LOOP = ('actuator', 'activation_pattern', 'analysis')
FINISHED = re.compile(r'run finished: .* \(step (\d+); ([\d.]+) s wall, (\d+) steps/s\)')
SERVING = re.compile(r'on ws://[\d.]+:(\d+)')
TS = 1e-3  # the simulator's control period in config/simulator.yaml


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _wait_text(log: Path, pattern: re.Pattern, timeout: float, proc) -> re.Match:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        match = pattern.search(log.read_text(errors='replace')) if log.exists() else None
        if match:
            return match
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f'{log.name}: no {pattern.pattern!r}:\n{log.read_text()[-800:]}')


def layout_topics() -> set[str]:
    """The topics config/foxglove/hop_ros.json's panels show."""
    layout = json.loads((ROOT / 'config' / 'foxglove' / 'hop_ros.json').read_text())
    return set(re.findall(r'"(/[^".]+)\.[^"]*"', json.dumps(layout['configById']))) | set(
        layout['configById']['3D!hopper']['topics'])


class Viewer(threading.Thread):
    """A client subscribed to ``topics`` (None: every channel); reads unless ``stalled``."""

    def __init__(self, port: int, stalled: bool, topics: set[str] | None = None) -> None:
        super().__init__(daemon=True)
        self.client = FoxgloveClient.connect(f'ws://127.0.0.1:{port}', 20)
        self.stalled = stalled
        self.topics = topics
        self.subscribed = threading.Event()
        self.stop = threading.Event()

    def run(self) -> None:
        c = self.client
        if not c.wait_for(lambda: c.topic_channel('/hopper/state') is not None, 30):
            return
        time.sleep(0.5)  # let the rest of the graph be advertised too
        c.wait_for(lambda: False, 0.2)
        c.subscribe(*sorted({ch['topic'] for ch in c.channels.values()
                             if self.topics is None or ch['topic'] in self.topics}))
        self.subscribed.set()
        if self.stalled:
            self.stop.wait()
            return
        try:
            while not self.stop.is_set():
                c.pump(0.1)
        except ConnectionClosed:
            pass


def run_once(setup: str, hops: int, max_rate: float, timeout: float, workdir: Path) -> dict:
    env = rosenv.ros_env(rosenv.pick_domain_id(), override=True)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get('PYTHONPATH', '')
                                                       .split(os.pathsep) if p])
    logs = workdir / f'{setup}_{time.monotonic_ns()}'
    logs.mkdir()
    procs = []

    def start(node: str, *args: str):
        log = logs / f'{node}.log'
        with open(log, 'wb') as fh:
            proc = rosenv.start(rosenv.node_command(f'hop_ros.nodes.{node}', [
                '--ros-args', '--params-file', str(ROOT / 'config' / f'{node}.yaml'), *args]),
                env, stdout=fh, stderr=subprocess.STDOUT)
        procs.append(proc)
        return proc, log

    viewer = None
    try:
        for node in LOOP:
            # The actuator pairs each state with its stamped activation (as the suite runs it).
            start(node, *(('-p', 'activation_source:=stamped') if node == 'actuator' else ()))
        after = list(LOOP)
        extra = None
        if setup == 'visualizer':
            extra, _ = start('visualizer')
            after.append('visualizer')
        elif setup != 'loop':
            bridge, bridge_log = start('bridge', '-p', 'port:=0', '-p', f'max_rate:={max_rate}')
            port = int(_wait_text(bridge_log, SERVING, 30, bridge).group(1))
            extra = bridge
        if setup in ('client', 'layout', 'stalled'):
            after.append('bridge')   # it subscribes hopper/state once the viewer asks for it
            viewer = Viewer(port, stalled=setup == 'stalled',
                            topics=layout_topics() if setup == 'layout' else None)
            viewer.start()
        cpu0 = _cpu_seconds(extra.pid) if extra is not None else 0.0
        sim, sim_log = start('simulator', '-p', f'max_hops:={hops}',
                             '-p', f'wait_for_nodes:=[{", ".join(after)}]')
        sim.wait(timeout)
        match = _wait_text(sim_log, FINISHED, 1, sim)
        result = {'setup': setup, 'steps': int(match.group(1)), 'wall': float(match.group(2)),
                  'rtf': int(match.group(3)) * TS}
        if extra is not None:
            # Its CPU over the run (start gate to exit, a little more than the stepping) as a
            # share of one core.
            result['cpu'] = (_cpu_seconds(extra.pid) - cpu0) / result['wall']
        if viewer is not None and setup == 'client':
            viewer.stop.set()
            viewer.join(5)
            # Over the stepping: from the first to the last state the client got (log times).
            states = [m.log_time for m in viewer.client.messages if m.topic == '/hopper/state']
            span = max((states[-1] - states[0]) * 1e-9, 1e-9) if len(states) > 1 else math.inf
            counts = Counter(m.topic for m in viewer.client.messages
                             if states and states[0] <= m.log_time <= states[-1])
            result['per_second'] = {t: n / span for t, n in sorted(counts.items())}
        return result
    finally:
        if viewer is not None:
            viewer.stop.set()
            viewer.join(5)
            viewer.client.close()
        for proc in reversed(procs):
            rosenv.stop(proc)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hops', type=int, default=20, help='apexes per run (20 = 10 s sim)')
    parser.add_argument('--rounds', type=int, default=3, help='runs per setup (3)')
    parser.add_argument('--max-rate', type=float, default=100.0,
                        help="the bridge's max_rate [Hz per volatile topic] (100)")
    parser.add_argument('--setups', nargs='+', choices=SETUPS, default=list(SETUPS))
    parser.add_argument('--timeout', type=float, default=120.0, help='bound of one run [s]')
    args = parser.parse_args(argv)
    results: dict[str, list[dict]] = {s: [] for s in args.setups}
    with tempfile.TemporaryDirectory(prefix='bench_bridge_') as tmp:
        for r in range(args.rounds):
            for setup in args.setups:
                res = run_once(setup, args.hops, args.max_rate, args.timeout, Path(tmp))
                results[setup].append(res)
                cpu = f', it used {100 * res["cpu"]:.0f} % of a core' if 'cpu' in res else ''
                print(f'round {r + 1} {setup:<10} RTF {res["rtf"]:.3f} '
                      f'({res["steps"]} steps in {res["wall"]:.2f} s wall{cpu})', flush=True)
    print(f'\nmedian lockstep RTF over {args.rounds} rounds ({args.hops} hops each, '
          f'max_rate {args.max_rate:g} Hz):')
    base = statistics.median(r['rtf'] for r in results['loop']) if 'loop' in results else None
    for setup, runs in results.items():
        med = statistics.median(r['rtf'] for r in runs)
        ratio = f'  x{med / base:.3f} of loop' if base else ''
        cpu = [r['cpu'] for r in runs if 'cpu' in r]
        cpu = f'  (it: {100 * statistics.median(cpu):.0f} % of a core)' if cpu else ''
        print(f'  {setup:<10} {med:.3f}{ratio}{cpu}')
    client_runs = [r['per_second'] for r in results.get('client', []) if 'per_second' in r]
    if client_runs:
        print('\nclient: messages received per second of wall time while the loop stepped '
          '(median over rounds):')
        for topic in sorted({t for r in client_runs for t in r}):
            print(f'  {topic:<28} {statistics.median(r.get(topic, 0.0) for r in client_runs):8.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
