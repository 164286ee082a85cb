"""The run's summary: what the observer saw, what the simulator reported, what the core predicts.

``summary.json`` keeps, among others: ``status``, ``S``, ``S_stderr``, ``fixed_point``,
``events`` (each with ``kind``, ``height``, ``sim_time``), ``pairs``, ``reset_steps`` (the step
of every release after the first), the loop's ``steps``, ``late_steps``, ``max_late_s`` and
``reply_latency_s`` (p50, p99, p99.9, max), and ``offline``: the fixed point and S the core
computes for the same pattern, sampled (the live physics) and continuous.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hop_ros.interfaces import APEX_EVENT, RELEASE_EVENT
from hop_ros.suite.config import SuiteConfig
from hop_ros.suite.observer import RunObserver, finite_or_none


def base_summary(cfg: SuiteConfig, domain_id: int, launcher: str) -> dict[str, Any]:
    return {
        'model': {'fl': cfg.fl, 'fv': cfg.fv}, 'pattern_file': str(cfg.pattern_file),
        'hops_requested': cfg.hops, 'mode': cfg.mode, 'composed': cfg.composed,
        'executor': cfg.executor, 'launcher': launcher, 'domain_id': domain_id,
        'namespace': cfg.namespace or '/', 'trigger': cfg.trigger,
        'parameters': {**cfg.node_params, **cfg.extra_params},
        'perturbation': {'every': cfg.perturb_every, 'size': cfg.perturb_size},
        'bag': str(cfg.record) if cfg.record else None,
    }


def fill_results(summary: dict[str, Any], obs: RunObserver, control_period: float) -> None:
    ts_ns = round(control_period * 1e9)
    events = obs.events
    releases = [e for e in events if e.kind == RELEASE_EVENT]
    est = obs.estimate or {}
    summary.update({
        'events': [{'kind': e.kind, 'height': e.height, 'sim_time': e.stamp_ns / 1e9}
                   for e in events],
        'apex_heights': [e.height for e in events if e.kind == APEX_EVENT],
        'releases': [e.height for e in releases],
        'reset_steps': [e.stamp_ns // ts_ns for e in releases[1:]],
        'pairs': obs.pairs,
        'apexes_analysed': len(obs.pairs),
        'fixed_point': finite_or_none(est.get('yfix')),
        'S': finite_or_none(est.get('S')),
        'S_stderr': finite_or_none(est.get('S_stderr')),
        'return_map': est or None,
    })
    outcome = obs.outcome()
    result = dict(outcome['result']) if outcome else {}
    summary['simulator'] = result or None
    summary['run_id'] = outcome['run_id'] if outcome else None
    for key in ('steps', 'late_steps', 'held_steps', 'late_fraction', 'max_late_s', 'slips',
                'slipped_s',
                'reply_latency_s', 'sim_time', 'real_time_factor'):
        summary[key] = result.get(key)


def offline_reference(cfg: SuiteConfig) -> dict[str, Any]:
    """The fixed point nearest the release height and its S, as the core computes them offline,
    for the sampled-control model (the live loop's physics) and the continuous one, with the
    run's trigger timed as the pattern node times it (PatternClock.for_pattern). The clock
    trigger's map is 2-D (hop-ros analyze --trigger clock): no S to compare a live fit with."""
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import nearest_fixed_point
    from hop_ros.model.trigger import nominal_timing

    pattern = load_pattern(cfg.pattern_file)
    out: dict[str, Any] = {}
    if cfg.trigger == 'clock':
        return out
    timing = nominal_timing(cfg.fl, cfg.fv, pattern.genes, pattern.release_height, cfg.trigger,
                            grid_step=pattern.grid_step)
    for name, ts in (('sampled', cfg.control_period), ('continuous', None)):
        fp = nearest_fixed_point(cfg.fl, cfg.fv, pattern.genes, cfg.release_height,
                                 grid_step=pattern.grid_step, control_period=ts, timing=timing)
        out[name] = {'fixed_point': fp.y if fp else None, 'S': fp.S if fp else None}
    out['sampled']['control_period'] = cfg.control_period
    return out


def format_summary(summary: dict[str, Any]) -> str:
    def f(x, fmt):
        return 'n/a' if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt % x

    lines = [f'M[{summary["model"]["fl"]},{summary["model"]["fv"]}]: {summary["status"]}; '
             f'{summary.get("apexes_analysed", 0)} apexes analysed; '
             f'yfix {f(summary.get("fixed_point"), "%.5f")} m, '
             f'S {f(summary.get("S"), "%.4f")} ± {f(summary.get("S_stderr"), "%.4f")}; '
             f'real-time factor {f(summary.get("real_time_factor"), "%.2f")}; '
             f'wall {f(summary.get("wall_time"), "%.1f")} s']
    if summary.get('mode') == 'realtime' and summary.get('steps'):
        latency = summary.get('reply_latency_s') or {}
        lines.append(f'  realtime: {summary["late_steps"]} of {summary["steps"]} steps late, '
                     f'{summary["held_steps"]} held, {summary["slips"]} slips, max lateness {f(summary.get("max_late_s"), "%.6f")} s, reply latency '
                     f'p50 {f(latency.get("p50"), "%.6f")} / p99 {f(latency.get("p99"), "%.6f")}'
                     f' / max {f(latency.get("max"), "%.6f")} s')
    for name, ref in (summary.get('offline') or {}).items():
        lines.append(f'  offline {name:<10} model: yfix {f(ref.get("fixed_point"), "%.5f")} m, '
                     f'S {f(ref.get("S"), "%.4f")}')
    return '\n'.join(lines)


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    from hop_ros.files import write_json

    write_json(path, summary)
