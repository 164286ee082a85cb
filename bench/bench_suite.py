"""Real-time factor of the lockstep loop at 1 kHz: four node processes vs --composed (issue 3).

Runs ``python -m hop_ros.suite`` (M[hill,hill], committed pattern, perturbations on, no bag)
alternately multi-process and composed, ``--repeats`` times each, and prints the real-time factor
(sim time / wall time of the stepping, from the simulator's own report) of every run, the medians and
their ratio. Goals: >= 2x real time multi-process, >= 8x composed.

    .venv/bin/python bench/bench_suite.py [--hops 40] [--repeats 2] [--executor events]

Each run is bounded (--timeout) and uses its own ROS domain; a whole bench takes < ~2 min.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _runs import run_suite  # noqa: E402

GOALS = {'multi-process': 2.0, 'composed': 8.0}


def run_once(composed: bool, hops: int, executor: str, timeout: float, workdir: Path) -> dict:
    return run_suite(['--hops', str(hops), '--executor', executor]
                     + (['--composed'] if composed else []), workdir, timeout)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hops', type=int, default=40, help='apexes per run (40 = 20 s sim)')
    parser.add_argument('--repeats', type=int, default=2, help='runs per mode (2)')
    parser.add_argument('--executor', choices=('events', 'single'), default='events')
    parser.add_argument('--timeout', type=float, default=60.0, help='bound of one run [s]')
    args = parser.parse_args(argv)
    if args.hops < 1 or args.repeats < 1:
        parser.error(f'--hops {args.hops} / --repeats {args.repeats}: expected integers >= 1')

    print(f'lockstep, Ts = 1 ms, M[hill,hill], {args.hops} apexes per run, executor '
          f'{args.executor}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}')
    results: dict[str, list[float]] = {'multi-process': [], 'composed': []}
    with tempfile.TemporaryDirectory(prefix='bench_suite_') as tmp:
        for i in range(args.repeats):
            for mode in ('multi-process', 'composed'):   # side by side, alternating
                s = run_once(mode == 'composed', args.hops, args.executor, args.timeout,
                             Path(tmp))
                rtf = s.get('real_time_factor')
                if rtf:
                    results[mode].append(rtf)
                stepping = (s.get('sim_time') or 0) / rtf if rtf else 0.0
                print(f'  run {i + 1} {mode:13s}: real-time factor '
                      f'{rtf if rtf is None else round(rtf, 2)}  (sim '
                      f'{s.get("sim_time") or 0:.1f} s in {stepping:.1f}'
                      f' s of stepping, {s.get("wall_time") or 0:.1f} s total; '
                      f'{s.get("status")})', flush=True)
    medians = {m: statistics.median(v) if v else float('nan') for m, v in results.items()}
    for mode, value in medians.items():
        verdict = 'meets' if value >= GOALS[mode] else 'BELOW'
        print(f'{mode:13s}: median real-time factor {value:.2f} ({verdict} the goal '
              f'>= {GOALS[mode]:g}x)')
    print(f'composed / multi-process: {medians["composed"] / medians["multi-process"]:.2f}x')
    return 0 if all(results.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
