"""``hop-ros plot BAG [-o FILE]``: one figure of a recorded run.

Panels, each where the bag has its topics: the apex heights over simulation time with the
releases (drops, perturbations) marked; the return map -- apex pairs (y_n, y_n+1) formed as the
analysis node forms them (a release starts a new chain, and the pair after it is "perturbed"),
the diagonal, the straight line :func:`hop_ros.model.analysis.fit_return_map` fits and its fixed
point yfix (and the last live estimate of ``analysis/return_map`` if recorded); and the traces
of height, ground force, muscle force and activation over simulation time (header stamps).
PNG, SVG or PDF by the output's extension. Reading the 1 kHz topics of a long run takes a
while: a progress bar shows it on a terminal (``--progress`` always, ``--no-traces`` skips them).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hop_ros.bag.errors import BagError
from hop_ros.interfaces import (ACTIVATION_STAMPED_TOPIC, APEX_EVENT, EVENT_TOPIC, FORCE_TOPIC,
                                RELEASE_EVENT, RETURN_MAP_FIELDS, RETURN_MAP_TOPIC, STATE_TOPIC)
from hop_ros.model.analysis import ReturnMapEstimate
from hop_ros.model.apex_pairs import FIT_HALFWIDTH, MIN_PAIRS, ApexPairs, windowed_fit
from hop_ros.model.progress import bar as progress_bar

FORMATS = ('.png', '.svg', '.pdf')
_NS = 1e-9


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


EVENTS, STATES, FORCES, ACTIVATIONS, ESTIMATES = (_absolute(t) for t in (
    EVENT_TOPIC, STATE_TOPIC, FORCE_TOPIC, ACTIVATION_STAMPED_TOPIC, RETURN_MAP_TOPIC))
TRACE_TOPICS = (STATES, FORCES, ACTIVATIONS)


@dataclass
class Trace:
    t: list[float] = field(default_factory=list)      # simulation time [s]
    value: list[float] = field(default_factory=list)

    def add(self, t: float, value: float) -> None:
        self.t.append(t)
        self.value.append(value)


@dataclass
class RunData:
    """What the figure shows, read from a bag."""

    apexes: list[tuple[float, float]] = field(default_factory=list)    # (sim time, height)
    releases: list[tuple[float, float]] = field(default_factory=list)
    pairs: list[tuple[float, float, bool]] = field(default_factory=list)  # y_n, y_n+1, perturbed
    live_estimate: dict | None = None           # last analysis/return_map, by RETURN_MAP_FIELDS
    traces: dict[str, Trace] = field(default_factory=dict)


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * _NS


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _first(values) -> float:
    return float(values[0]) if len(values) else math.nan


def read_run(bag, *, traces: bool = True, progress: bool | None = None) -> RunData:
    """The run in ``bag`` (BagError if it cannot be read or holds nothing to plot)."""
    from hop_ros.bag.reader import bag_topics, read_bag

    present = {t.name: t for t in bag_topics(bag)}
    wanted = [t for t in (EVENTS, ESTIMATES) + (TRACE_TOPICS if traces else ()) if t in present]
    if EVENTS not in present and not (traces and STATES in present):
        raise BagError(f'{bag}: no {EVENTS} and no {STATES}: nothing to plot (topics: '
                       f'{", ".join(sorted(present)) or "none"})')
    total = sum(present[t].message_count for t in wanted)
    data = RunData()
    pairing = ApexPairs()
    for name in ('height', 'ground force', 'muscle force', 'activation'):
        data.traces[name] = Trace()
    activation_from_force = traces and FORCES in present
    # Events in the order of their stamps, the estimate published last: a durable sample that a
    # late-matched recorder got by repair is logged after newer ones (docs/bags.md).
    events: list[tuple[int, float, str, float]] = []   # (stamp ns, stamp s, kind, height)
    estimate_time = None
    bar = progress_bar(total, f'reading {Path(bag).name}', progress, unit='msg', unit_scale=True)
    try:
        for i, m in enumerate(read_bag(bag, topics=wanted)):
            if bar is not None and i and i % 1000 == 0:
                bar.update(1000)
            msg = m.decode()
            if m.topic == EVENTS:
                events.append((_stamp_ns(msg), _stamp_s(msg),
                               msg.name[0] if len(msg.name) else '', _first(msg.position)))
            elif m.topic == ESTIMATES:
                if len(msg.data) == len(RETURN_MAP_FIELDS) and (
                        estimate_time is None or m.publish_time_ns >= estimate_time):
                    estimate_time = m.publish_time_ns
                    data.live_estimate = dict(zip(RETURN_MAP_FIELDS, map(float, msg.data)))
            elif m.topic == STATES:
                t = _stamp_s(msg)
                data.traces['height'].add(t, _first(msg.position))
                data.traces['ground force'].add(t, _first(msg.effort))
            elif m.topic == FORCES:
                t = _stamp_s(msg)
                data.traces['muscle force'].add(t, _first(msg.effort))
                data.traces['activation'].add(t, _first(msg.position))   # the activation used
            elif m.topic == ACTIVATIONS and not activation_from_force:
                data.traces['activation'].add(_stamp_s(msg), _first(msg.position))
    finally:
        if bar is not None:
            bar.close()
    for stamp, t, kind, height in sorted(events, key=lambda e: e[0]):
        if kind == APEX_EVENT:
            data.apexes.append((t, height))
        elif kind == RELEASE_EVENT:
            data.releases.append((t, height))
        if kind in (APEX_EVENT, RELEASE_EVENT) and math.isfinite(height):
            pair = pairing.add(kind, height, stamp)
            if pair is not None:
                data.pairs.append(pair)
    data.traces = {k: v for k, v in data.traces.items() if v.t}
    if not (data.apexes or data.releases or data.traces):
        raise BagError(f'{bag}: no apex/release events and no states in {", ".join(wanted)}: '
                       'nothing to plot')
    return data


def fit(pairs: Iterable[tuple[float, float, bool]], halfwidth: float = FIT_HALFWIDTH,
        min_pairs: int = MIN_PAIRS) -> ReturnMapEstimate | None:
    """The analysis node's fit of these pairs (y_n, y_next, perturbed), or None where it would
    publish none (:func:`hop_ros.model.apex_pairs.windowed_fit`; halfwidth 0: every pair)."""
    pairs = list(pairs)
    return windowed_fit(ApexPairs([p[0] for p in pairs], [p[1] for p in pairs],
                                  [bool(p[2]) for p in pairs]), min_pairs, halfwidth)


def plot_run(data: RunData, out: Path, *, title: str = '', halfwidth: float = FIT_HALFWIDTH,
             min_pairs: int = MIN_PAIRS) -> Path:
    """Draw ``data`` into ``out`` (format from the extension); returns ``out``."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    traces = [k for k in ('height', 'ground force', 'muscle force', 'activation')
              if k in data.traces]
    trace_rows = ['height'] * ('height' in traces) + \
        ['force'] * any(k in traces for k in ('ground force', 'muscle force')) + \
        ['activation'] * ('activation' in traces)
    top = bool(data.apexes or data.releases or data.pairs)
    rows = [3.6] * top + [1.3] * len(trace_rows)
    # Constrained layout makes room for the legends under the top panels.
    fig = plt.figure(figsize=(12, 1.0 + 1.8 * len(trace_rows) + (5.5 if top else 0)),
                     layout='constrained')
    grid = fig.add_gridspec(len(rows), 2, height_ratios=rows)
    if top:
        _apex_panel(fig.add_subplot(grid[0, 0]), data)
        _map_panel(fig.add_subplot(grid[0, 1]), data, halfwidth, min_pairs)
    shared = None
    for i, row in enumerate(trace_rows, start=int(top)):
        ax = fig.add_subplot(grid[i, :], sharex=shared)
        shared = shared or ax
        if row == 'height':
            _trace(ax, data.traces['height'], 'height y', 'C0')
            ax.set_ylabel('height [m]')
        elif row == 'force':
            for k, color in (('ground force', 'C2'), ('muscle force', 'C3')):
                if k in data.traces:
                    _trace(ax, data.traces[k], k, color)
            ax.set_ylabel('force [N]')
        else:
            _trace(ax, data.traces['activation'], 'activation used', 'C4', step=True)
            ax.set_ylabel('activation')
            ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize='small')
        if i < len(rows) - 1:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel('simulation time [s]')
    if title:
        fig.suptitle(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _trace(ax, trace: Trace, label: str, color: str, step: bool = False) -> None:
    t, v = np.asarray(trace.t), np.asarray(trace.value)
    if step:
        ax.step(t, v, where='post', color=color, lw=0.8, label=label)
    else:
        ax.plot(t, v, color=color, lw=0.8, label=label)


def _apex_panel(ax, data: RunData) -> None:
    if data.apexes:
        t, y = zip(*data.apexes)
        ax.plot(t, y, 'o-', ms=3, lw=0.8, color='C0', label=f'apex heights ({len(t)})')
    for i, (t, y) in enumerate(data.releases):
        ax.axvline(t, color='C3', ls='--', lw=0.8, alpha=0.6)
        ax.plot([t], [y], 'v', color='C3', ms=6,
                label=f'releases ({len(data.releases)})' if i == 0 else None)
    ax.set(xlabel='simulation time [s]', ylabel='height [m]', title='apex series')
    ax.grid(alpha=0.3)
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize='small',
              frameon=False)


def _map_panel(ax, data: RunData, halfwidth: float, min_pairs: int) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.set(xlabel='y_n [m]', ylabel='y_n+1 [m]', title='return map')
    ax.grid(alpha=0.3)
    if not data.pairs:
        ax.text(0.5, 0.5, 'no apex pairs', ha='center', va='center', transform=ax.transAxes)
        return
    x = np.array([p[0] for p in data.pairs])
    y = np.array([p[1] for p in data.pairs])
    perturbed = np.array([p[2] for p in data.pairs], dtype=bool)
    lo, hi = float(min(x.min(), y.min())), float(max(x.max(), y.max()))
    pad = max(hi - lo, 1e-3) * 0.08
    span = np.array([lo - pad, hi + pad])
    ax.plot(span, span, color='0.5', lw=0.8, label='diagonal y_n+1 = y_n')
    ax.plot(x[~perturbed], y[~perturbed], 'o', ms=4, color='C0', label='pairs')
    if perturbed.any():
        ax.plot(x[perturbed], y[perturbed], 's', ms=5, mfc='none', color='C3',
                label='pairs after a release')
    est = fit(data.pairs, halfwidth, min_pairs)
    if est is not None:
        where = f', |y_n - yfix| <= {halfwidth:g} m' if halfwidth > 0 else ''
        ax.plot(span, est.yfix + est.S * (span - est.yfix), color='C1', lw=1.2,
                label=f'fit: S = {est.S:.3f}, n = {est.n}{where}')
        ax.plot([est.yfix], [est.yfix], '*', ms=12, color='C1',
                label=f'yfix = {est.yfix:.4f} m')
    live = data.live_estimate
    if live and math.isfinite(live['S']) and math.isfinite(live['yfix']):
        ax.plot([live['yfix']], [live['yfix']], 'x', ms=9, color='k',
                label=f'live estimate: S = {live["S"]:.3f}, yfix = {live["yfix"]:.4f} m')
    # Same range on both axes, so the diagonal is at 45 degrees; the legend goes below, off
    # the points.
    ax.set(xlim=tuple(span), ylim=tuple(span))
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize='small',
              frameon=False)


# --- the command -----------------------------------------------------------------------------

def _output(value: str) -> Path:
    path = Path(value)
    if path.suffix.lower() not in FORMATS:
        raise argparse.ArgumentTypeError(f'{value!r}: expected a file name ending in '
                                         f'{", ".join(FORMATS)}')
    return path


def _halfwidth(value: str) -> float:
    try:
        h = float(value)
    except ValueError:
        h = math.nan
    if not (math.isfinite(h) and h >= 0):
        raise argparse.ArgumentTypeError(f'{value!r}: expected a width >= 0 [m]')
    return h


def default_output(bag: str) -> Path:
    path = Path(bag)
    return path.with_suffix('.png') if path.suffix == '.mcap' else \
        path.parent / f'{path.resolve().name}.png'


def _cmd_plot(args) -> int:
    out = args.output or default_output(args.bag)
    data = read_run(args.bag, traces=not args.no_traces,
                    progress=True if args.progress else None)
    plot_run(data, out, title=args.title if args.title is not None else Path(args.bag).name,
             halfwidth=args.fit_halfwidth, min_pairs=args.min_pairs)
    est = fit(data.pairs, args.fit_halfwidth, args.min_pairs)
    summary = (f'S = {est.S:.4f}, yfix = {est.yfix:.4f} m from {est.n} pairs'
               if est is not None else 'no fit (too few perturbed pairs near a fixed point)')
    print(f'{out}: {len(data.apexes)} apexes, {len(data.releases)} releases, {summary}')
    return 0


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``plot`` to the project CLI's subparsers."""
    p = subparsers.add_parser(
        'plot', help='a figure of a recorded run: apexes, return map, traces',
        description=__doc__.split('\n\n')[1].replace('\n', ' '))
    p.add_argument('bag', metavar='BAG', help='bag directory (or one .mcap file)')
    p.add_argument('-o', '--output', type=_output,
                   help='figure file: .png, .svg or .pdf (default: BAG.png beside the bag)')
    p.add_argument('--fit-halfwidth', type=_halfwidth, default=FIT_HALFWIDTH, metavar='M',
                   help=f'fit only pairs with |y_n - yfix| <= M [m], as the analysis node '
                        f'(default {FIT_HALFWIDTH:g}; 0: all pairs)')
    p.add_argument('--min-pairs', type=int, default=MIN_PAIRS, metavar='N',
                   help=f'perturbed pairs the fit needs, as the analysis node ({MIN_PAIRS})')
    p.add_argument('--no-traces', action='store_true',
                   help='skip the 1 kHz topics (height, forces, activation): a quick look')
    p.add_argument('--title', help='figure title (default: the bag name)')
    p.add_argument('--progress', action='store_true', help='show a progress bar even if not a tty')
    p.set_defaults(func=_cmd_plot)
    return p
