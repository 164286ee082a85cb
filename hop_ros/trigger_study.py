"""Trigger timing, the test of section 4.1: which models stay stable when the pattern is not
restarted at the apex.

For each of the nine models and each pattern set (the optimal patterns of Table 2, the mean
pattern of Table 3) the pattern runs under the three triggers of ``hop_ros.model.trigger``, all
timed from the same nominal periodic hop (``nominal_timing``). Apex and touch-down: the 1-D
return map (fixed point, S, convergence); clock: the 2-D (height, phase) map and its Floquet
multipliers. The clock's Jacobian must reproduce the other two slopes at the same orbit
(``floquet.analyze_clock``); the study records both and their difference.

"stable" is local: |S| < 1 at the primary fixed point, or every Floquet multiplier inside the
unit circle; from how many release heights 1.01 ... 1.20 m the iterated map gets there is
``converged_from``.

The paper's claim (4.1) is that stability "originates from the force-velocity relation rather
than from the shape of the activation pattern": a model whose stability survives every trigger
owes it to the muscle, one that is stable under one trigger only owes it to the timing.
"""

from __future__ import annotations

import math

from hop_ros.files import json_safe
from hop_ros.model.analysis import analyze_pattern
from hop_ros.model.floquet import analyze_clock, height_map_multiplier
from hop_ros.model.muscle import MODELS, model_key
from hop_ros.model.params import Params
from hop_ros.model.trigger import TRIGGERS, nominal_timing


def trigger_row(fl: str, fv: str, pattern, params: Params | None = None) -> dict:
    """All three triggers for one model and pattern (activation.Pattern)."""
    params = params or Params()
    genes, rh, gs = pattern.genes, pattern.release_height, pattern.grid_step
    row: dict = {}
    slopes = {}
    for trigger in ('apex', 'touchdown'):
        timing = nominal_timing(fl, fv, genes, rh, trigger, params, grid_step=gs)
        a = analyze_pattern(fl, fv, genes, rh, params, grid_step=gs, timing=timing)
        cell = {'timing': timing.to_dict(), 'yfix': a.yfix, 'S': a.S, 'identity': a.identity,
                'stable': bool(a.stable),
                'converged_from': f'{sum(a.converges_from["converged"])}/'
                                  f'{len(a.converges_from["converged"])}',
                'fixed_points': [p.to_dict() for p in a.fixed_points]}
        if math.isfinite(a.yfix) and not a.identity:
            m = height_map_multiplier(fl, fv, genes, a.yfix, params, grid_step=gs, timing=timing)
            cell['multiplier'] = m.values[0].real if m.values else None
            cell['multiplier_step_spread'] = m.spread
        slopes[trigger] = (a.yfix, a.S)
        row[trigger] = cell
    timing = nominal_timing(fl, fv, genes, rh, 'clock', params, grid_step=gs)
    c = analyze_clock(fl, fv, genes, timing, params, grid_step=gs, phase_points=1)
    cell = {'timing': timing.to_dict(), 'fixed_point': c.fixed_point,
            'stable': bool(c.multipliers is not None and c.multipliers.stable),
            'converged_from': f'{sum(c.converges_from["converged"])}/'
                              f'{len(c.converges_from["converged"])}'}
    if c.multipliers is not None:
        cell['multipliers'] = [[v.real, v.imag] for v in c.multipliers.values]
        cell['moduli'] = c.multipliers.moduli
        cell['verdict'] = c.multipliers.verdict
        cell['jacobian'] = c.multipliers.jacobian
        cell['step_spread'] = c.multipliers.spread
        J = c.multipliers.jacobian
        cell['determinant'] = J[0][0] * J[1][1] - J[0][1] * J[1][0]
        checks = dict(c.checks)
        for trigger, name in (('apex', 'S_apex_from_J'), ('touchdown', 'S_touchdown_from_J')):
            y, S = slopes[trigger]
            same_orbit = math.isfinite(y) and abs(y - c.fixed_point[0]) < 1e-7
            checks[f'{trigger}_S'] = S
            checks[f'{trigger}_difference'] = (checks[name] - S) if same_orbit else None
        cell['checks'] = checks
    row['clock'] = cell
    row['stable_under'] = [t for t in TRIGGERS if row[t]['stable']]
    return json_safe(row)


def trigger_study(patterns: dict, mean, params: Params | None = None) -> dict:
    """{'optimal': {M[..]: row}, 'mean': {M[..]: row}}; patterns keyed 'fl,fv'."""
    out = {'optimal': {}, 'mean': {}}
    for fl, fv in MODELS:
        out['optimal'][model_key(fl, fv)] = trigger_row(fl, fv, patterns[f'{fl},{fv}'], params)
        out['mean'][model_key(fl, fv)] = trigger_row(fl, fv, mean, params)
    return out


def _cell(c: dict, trigger: str) -> str:
    if trigger == 'clock':
        if 'moduli' not in c:
            return 'no fixed point'
        mods = '/'.join(f'{m:.2f}' for m in c['moduli'])
        return f'|l| {mods} {c["verdict"]}'
    if c['yfix'] is None:
        return 'no fixed point'
    if c['identity']:
        return 'identity (S=1) no'
    return f'S {c["S"]:+.2f} {"yes" if c["stable"] else "no"}'


def format_trigger_study(study: dict) -> str:
    lines = []
    for name, title in (('optimal', 'optimal patterns (Table 2)'),
                        ('mean', 'mean pattern (Table 3)')):
        lines.append(f'Trigger timing, {title}: slope or Floquet moduli, stable?')
        lines.append(f'{"model":<22}{"apex":>22}{"touchdown":>22}{"clock":>26}  stable under')
        for k, row in study[name].items():
            lines.append(f'{k:<22}{_cell(row["apex"], "apex"):>22}'
                         f'{_cell(row["touchdown"], "touchdown"):>22}'
                         f'{_cell(row["clock"], "clock"):>26}  '
                         f'{", ".join(row["stable_under"]) or "none"}')
        lines.append('')
    return '\n'.join(lines)
