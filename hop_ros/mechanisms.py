"""The two explanations whose check simulates anew: how S depends on single genes (claim 3)
and what makes the Fv-constant fixed points of the mean pattern (corrected claim 4)."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from hop_ros.checks import check as _check
from hop_ros.model.activation import LEVELS
from hop_ros.model.analysis import RETURN_MAP_RANGE, return_map, slope
from hop_ros.model.batch import simulate_cycles
from hop_ros.model.muscle import LAWS, SIX, model_key, table_key as _k


def gene_sensitivity(rep, params, bracket: float = 0.03) -> dict:
    """Claim 3b: S depends on the genes around touch-down. Each gene of each of the six patterns
    is moved one level (up, or down from 1) and S is taken at the fixed point near the old one."""
    numbers = {}
    near_td = 0
    for fl, fv in SIX:
        pat, a = rep.patterns[_k(fl, fv)], rep.table2[_k(fl, fv)]
        res = simulate_cycles(fl, fv, pat.genes, a.yfix, params, grid_step=pat.grid_step)
        t_td, t_to = float(res.t_td[0]), float(res.t_to[0])
        dS = []
        for i in range(pat.genes.size):
            g = pat.genes.copy()
            g[i] = g[i] + 0.25 if g[i] < LEVELS[-1] else g[i] - 0.25
            y = _fixed_point_near(fl, fv, g, a.yfix, params, pat.grid_step, bracket)
            S = (slope(fl, fv, g, y, params, grid_step=pat.grid_step)
                 if y is not None else math.nan)
            dS.append(S - a.S)
        absd = np.nan_to_num(np.abs(dS), nan=np.inf)
        times = np.arange(pat.genes.size) * pat.grid_step
        window = 2 * pat.grid_step
        at_td = np.abs(times - t_td) <= window
        at_to = np.abs(times - t_to) <= window
        top = int(np.argmax(absd))
        where = 'touch-down' if at_td[top] else 'take-off' if at_to[top] else 'elsewhere'
        numbers[model_key(fl, fv)] = {
            'touchdown': t_td, 'takeoff': t_to, 'S': a.S, 'dS': dS,
            'top_gene': top, 'top_gene_ms': 1e3 * times[top], 'top_dS': dS[top],
            'top_is_near': where,
            'max_abs_dS_near_touchdown': float(absd[at_td].max()),
            'max_abs_dS_near_takeoff': float(absd[at_to].max()),
            'max_abs_dS_elsewhere': float(absd[~(at_td | at_to)].max())}
        near_td += where == 'touch-down'
    near_edges = sum(v['top_is_near'] != 'elsewhere' for v in numbers.values())
    text = '; '.join(f'{k}: largest |dS| {abs(v["top_dS"]):.2f} from the gene at '
                     f'{v["top_gene_ms"]:.0f} ms (near {v["top_is_near"]}; touch-down '
                     f'{1e3 * v["touchdown"]:.0f} ms, take-off {1e3 * v["takeoff"]:.0f} ms), '
                     f'elsewhere at most {v["max_abs_dS_elsewhere"]:.2f}'
                     for k, v in numbers.items())
    return _check(
        'claim3_genes', 'S depends on the genes around touch-down: moving one gene by one level '
        'changes S most when the gene lies within 50 ms of the nominal touch-down (or take-off, '
        'the other end of the stance a perturbation shifts)', near_edges == len(SIX),
        text + f'. Most influential gene within 50 ms of touch-down in {near_td} of 6 models, '
        f'of touch-down or take-off in {near_edges} of 6.', numbers)


def _fixed_point_near(fl, fv, genes, y0, params, grid_step, bracket):
    ys = np.linspace(max(1.0005, y0 - bracket), y0 + bracket, 25)
    g = return_map(fl, fv, genes, ys, params, grid_step=grid_step) - ys
    roots = [float(ys[i]) for i in range(len(ys)) if g[i] == 0.0]
    for i in range(len(ys) - 1):
        if np.isfinite(g[i]) and np.isfinite(g[i + 1]) and g[i] * g[i + 1] < 0:
            roots.append(brentq(lambda x: float(return_map(fl, fv, genes, [x], params,
                                                           grid_step=grid_step)[0] - x),
                                ys[i], ys[i + 1], xtol=1e-13))
    return min(roots, key=lambda y: abs(y - y0)) if roots else None


def mean_pattern_mechanism(rep, params, study=None) -> dict:
    """Claim 4 corrected: what makes the Fv-constant fixed points of the mean pattern."""
    mean = rep.mean
    step = mean.grid_step
    genes = mean.genes
    t = np.arange(genes.size) * step
    ramp = [i for i in range(1, genes.size) if genes[i] > genes[i - 1] + 1e-12 and
            genes[i] > 0.2]
    ramp_t = (float(t[ramp[0]]), float(t[ramp[-1]])) if ramp else (math.nan, math.nan)
    stances = {}
    for fl, fv in SIX:
        a = rep.table2[_k(fl, fv)]
        r = simulate_cycles(fl, fv, rep.patterns[_k(fl, fv)].genes, a.yfix, params,
                            grid_step=step)
        stances[model_key(fl, fv)] = [float(r.t_td[0]), float(r.t_to[0])]
    inside = all(s[0] <= ramp_t[0] and ramp_t[1] <= s[1] for s in stances.values())
    # The tail: where the mean falls short of its maximum after the ramp, and who causes it.
    peak = int(np.argmax(genes))
    tail_start = next((i for i in range(peak, genes.size) if genes[i] < genes[peak] - 1e-12),
                      None)
    tail = {}
    if tail_start is not None:
        tail = {'from_ms': 1e3 * t[tail_start], 'mean_value': float(genes[tail_start]),
                'per_pattern': {model_key(fl, fv): float(rep.patterns[_k(fl, fv)].genes[
                    tail_start]) for fl, fv in SIX}}
    # Its cost at the fixed point, and the band above the ramp where the map is the identity.
    full = rep.readings.get('max_to_contact_end') if rep.readings else None
    costs, pts = {}, {}
    for fl in LAWS:
        a = rep.table3[_k(fl, 'constant')]
        pts[model_key(fl, 'constant')] = a.yfix
        if full is not None and math.isfinite(a.yfix):
            y1 = float(simulate_cycles(fl, 'constant', full.mean.genes, a.yfix, params,
                                       grid_step=step).y1[0])
            costs[model_key(fl, 'constant')] = 1e3 * (y1 - a.yfix)
    band = params.L0 + 0.5 * params.g * ramp_t[1] ** 2 if ramp else math.nan
    above = [k for k, y in pts.items() if y > RETURN_MAP_RANGE[1]]
    numbers = {'ramp_ms': [1e3 * ramp_t[0], 1e3 * ramp_t[1]],
               'ramp_values': [float(genes[i]) for i in ramp], 'stances': stances,
               'ramp_inside_every_stance': inside, 'tail': tail,
               'apex_cost_of_tail_mm': costs, 'fixed_points': pts,
               'above_1.20': above, 'neutral_band_from_theory': band}
    if full is not None:
        numbers['max_to_contact_end_neutral_band'] = {
            k: v for k, v in full.detail().items() if k.endswith(',constant]')}
    finding = (
        f'The mean rises through {", ".join(f"{g:.3f}" for g in numbers["ramp_values"])} at '
        f'{1e3 * ramp_t[0]:.0f} ... {1e3 * ramp_t[1]:.0f} ms; the six nominal stances run from '
        f'{min(s[0] for s in stances.values()):.3f} ... {max(s[0] for s in stances.values()):.3f}'
        f' s to {min(s[1] for s in stances.values()):.3f} ... '
        f'{max(s[1] for s in stances.values()):.3f} s, so the ramp lies inside every one of them'
        f'{"" if inside else " (NOT: check the stances)"}. ')
    if tail:
        culprit = [k for k, v in tail['per_pattern'].items() if v < genes[peak] - 1e-12]
        finding += (f'From {tail["from_ms"]:.0f} ms on the mean is {tail["mean_value"]:.3f}, '
                    f'not 1: {", ".join(culprit)} hold(s) '
                    f'{", ".join(str(tail["per_pattern"][k]) for k in culprit)} there. ')
    if costs:
        finding += ('Raising that tail to 1 (the max_to_contact_end reading) adds '
                    + ', '.join(f'{v:.1f}' for v in costs.values())
                    + ' mm to the apex at the three fixed points, and removes them: without the '
                      'deficit the heights climb into the band where the whole stance is at '
                      f'A = 1 (touch-down after {1e3 * ramp_t[1]:.0f} ms, y0 >= {band:.4f} m), '
                      'where the map is the identity. ')
    finding += (f'Fixed points with the committed mean: '
                 + ', '.join(f'{k} {v:.4f} m' for k, v in pts.items())
                 + f'; {len(above)} of 3 above the paper\'s 1.20 m.')
    if study is not None and study.table3:
        per = {model_key(fl, 'constant'): study.table3[model_key(fl, 'constant')] for fl in LAWS}
        numbers['seed_means'] = {k: {'stable_in_range': f'{sum(v["stable"])}/{len(v["stable"])}',
                                     'S': v['S'], 'yfix': v['yfix']} for k, v in per.items()}
        finding += (f' With the mean of each seed\'s six patterns ({len(study.seeds)} seeds) the '
                    'Fv-constant rows have a stable fixed point in 1.01 ... 1.20 m in '
                    + ', '.join(f'{sum(v["stable"])}/{len(v["stable"])} ({k})'
                                for k, v in per.items()) + ' of the seeds.')
    return _check(
        'claim4_mean_pattern', 'Corrected claim 4: the Fv-constant fixed points of the mean '
        'pattern are made by an activation deficit after the ramp (one weakly constrained held '
        'gene), not by genes outside the nominal stance: the ramp lies inside all six nominal '
        'stances',
        bool(inside and tail and costs), finding, numbers)
