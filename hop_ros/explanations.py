"""Every explanation the results give, checked by a computation.

Each check returns a dict: ``id``, ``claim`` (what is said), ``holds`` (True/False, or None when
the study it needs was not run), ``finding`` (one paragraph with the measured numbers),
``numbers`` (the same numbers, machine-readable) and ``command`` (what prints them). The two
that simulate anew are in :mod:`hop_ros.mechanisms`.
"""

from __future__ import annotations

import numpy as np

from hop_ros.checks import check as _check
from hop_ros.mechanisms import gene_sensitivity, mean_pattern_mechanism
from hop_ros.model.analysis import RETURN_MAP_RANGE, IDENTITY_TOL, return_map
from hop_ros.model.muscle import LAWS, MODELS, SIX, table_key as _k


# --- Table 2 ---------------------------------------------------------------------------------

def fv_constant_rows(rep, paper) -> dict:
    rows = {}
    for fl in LAWS:
        a, p = rep.table2[_k(fl, 'constant')], paper['table2'][_k(fl, 'constant')]
        rows[f'M[{fl},constant]'] = {'yfix': a.yfix, 'paper_yfix': p['yfix'],
                                     'diff_mm': 1e3 * (a.yfix - p['yfix']), 'CEL': a.CEL,
                                     'f': a.f, 'S': a.S, 'identity': a.identity}
    worst = max(abs(r['diff_mm']) for r in rows.values())
    holds = worst <= 1.0 and all(abs(r['CEL'] - 1) < 1e-3 and abs(r['f'] - 2) < 5e-3
                                 for r in rows.values())
    return _check(
        'claim1_fv_constant', 'Fv constant: yfix within 1 mm of the published 1.145 / 1.097 / '
        '1.137 m, CEL = 1, f = 2.00 Hz', holds,
        f'yfix differs from the table by at most {worst:.2f} mm; CEL '
        + ', '.join(f'{r["CEL"]:.4f}' for r in rows.values()) + '; f '
        + ', '.join(f'{r["f"]:.4f}' for r in rows.values()) + ' Hz.', rows)


def full_activation(rep, params) -> dict:
    y0s = np.linspace(*RETURN_MAP_RANGE, 20)
    numbers = {}
    for fl in LAWS:
        k = _k(fl, 'constant')
        prov = rep.patterns[k].provenance
        ones = np.ones(rep.patterns[k].genes.size)
        ident = float(np.nanmax(np.abs(return_map(fl, 'constant', ones, y0s, params) - y0s)))
        numbers[f'M[{fl},constant]'] = {
            'winner': 'full activation' if prov.get('seed') is None else f'GA seed '
                      f'{prov.get("seed")}',
            'P_winner': prov.get('fitness'), 'P_full_activation': prov.get(
                'full_activation_fitness'),
            'S': rep.table2[k].S, 'identity': rep.table2[k].identity,
            'A1_map_max_abs_y1_minus_y0': ident}
    lc = numbers['M[linear,constant]']
    holds = (numbers['M[constant,constant]']['identity'] and numbers['M[hill,constant]'][
        'identity'] and lc['winner'] != 'full activation' and
        lc['P_winner'] > lc['P_full_activation'] and
        all(v['A1_map_max_abs_y1_minus_y0'] < IDENTITY_TOL for v in numbers.values()))
    return _check(
        'claim1_full_activation', 'Full activation (A = 1) is the optimum of M[constant,constant] '
        'and M[hill,constant] and makes the map the identity (S = 1); for M[linear,constant] the '
        'GA found a fitter pattern than A = 1, whose map is not the identity, while A = 1 on that '
        'model is exactly conservative too', holds,
        f'M[linear,constant]: GA pattern P = {lc["P_winner"]:.5f} against A = 1 '
        f'P = {lc["P_full_activation"]:.5f}, S = {lc["S"]:.2f}; with A = 1 every Fv-constant '
        f'map is the identity to '
        f'{max(v["A1_map_max_abs_y1_minus_y0"] for v in numbers.values()):.1e} m on '
        f'1.01 ... 1.20 m.', numbers)


def performance_and_f(rep, paper, study=None) -> dict:
    """Claim 2: our P is above the published P; why the paper's f < 2 Hz is open."""
    numbers = {'six': {}}
    for fl, fv in SIX:
        a, p = rep.table2[_k(fl, fv)], paper['table2'][_k(fl, fv)]
        numbers['six'][f'M[{fl},{fv}]'] = {'P': a.P, 'paper_P': p['P'], 'f': a.f,
                                           'paper_f': p['f']}
    above = all(r['P'] >= r['paper_P'] for r in numbers['six'].values())
    fs = [r['f'] for r in numbers['six'].values()]
    hop = rep.readings_six().get('fitness_hop') if rep.readings else None
    text = (f'P is at or above the published P in {"all" if above else "not all"} six rows; '
            f'f = {min(fs):.3f} ... {max(fs):.3f} Hz (the T = 0.5 s kink of w(T)), where the '
            f'paper has 1.86 ... 1.99 Hz.')
    holds = None
    if hop:
        hf = [r['f'] for r in hop.values()]
        dy = [r['yfix'] - paper['table2'][k[2:-1]]['yfix'] for k, r in hop.items()]
        numbers['fitness_hop'] = {'f_min': min(hf), 'f_max': max(hf), 'yfix_shift_max': max(dy),
                                  'yfix_shift_min': min(dy)}
        text += (f' Fitness on y1 - L0 (the fitness_hop reading) gives f = {min(hf):.2f} ... '
                 f'{max(hf):.2f} Hz but moves yfix by {min(dy):+.3f} ... {max(dy):+.3f} m from '
                 f'Table 2.')
    if study is not None:
        from hop_ros.seed_study import ga_convergence
        conv = ga_convergence(study)
        early = {g: [min(v[g][0] for v in conv.values()), max(v[g][1] for v in conv.values())]
                 for g in ('5', '10', '20', '100')}
        numbers['ga_stopped_early_f'] = early
        six = [study.f_at[f'M[{fl},{fv}]'] for fl, fv in SIX if f'M[{fl},{fv}]' in study.f_at]
        below = sum(1 for v in six for g in (5, 10, 20) for f in v[g] if f < 1.99)
        total = sum(len(v[g]) for v in six for g in (5, 10, 20))
        numbers['early_f_below_1.99'] = f'{below}/{total}'
        # Could an early stop explain each published f? Is it inside that model's early range?
        inside = {}
        for k, d in conv.items():
            lo = min(d[g][0] for g in ('5', '10', '20'))
            hi = max(d[g][1] for g in ('5', '10', '20'))
            inside[k] = {'paper_f': numbers['six'][k]['paper_f'], 'early_min': lo,
                         'early_max': hi,
                         'inside': bool(lo <= numbers['six'][k]['paper_f'] <= hi)}
        numbers['paper_f_inside_early_range'] = inside
        n_in = sum(v['inside'] for v in inside.values())
        text += (f' A GA stopped after 5 / 10 / 20 generations ({len(study.seeds)} seeds, six '
                 f'models) returns f = {early["5"][0]:.2f} ... {early["5"][1]:.2f} / '
                 f'{early["10"][0]:.2f} ... {early["10"][1]:.2f} / {early["20"][0]:.2f} ... '
                 f'{early["20"][1]:.2f} Hz, {below} of {total} below 1.99 Hz: it approaches the '
                 f'kink mostly from above. The published f lies inside that model\'s early-stop '
                 f'range for {n_in} of 6 models ('
                 + ', '.join(f'{k} {v["paper_f"]:g} Hz vs {v["early_min"]:.2f} ... '
                             f'{v["early_max"]:.2f}' for k, v in inside.items())
                 + '). Neither an early stop nor the hop fitness reproduces the published f; '
                   'the cause is open.')
        holds = above and n_in <= 1
    return _check(
        'claim2_performance', 'P above the published P in all six Fv-linear/Hill rows, every '
        'optimum at the T = 0.5 s kink (f = 2.00 Hz). Corrected: the published 1.86 ... 1.99 Hz '
        'are not explained by an unconverged GA (which sits at f > 2 Hz early on) nor by the hop '
        'fitness (which moves yfix); their cause is open', holds, text, numbers,
        'hop-ros reproduce --seeds 20')


def ordering_committed(rep) -> dict:
    rows = {}
    ok = True
    lower = True
    for fl in LAWS:
        h, lin, c = (rep.table2[_k(fl, fv)] for fv in ('hill', 'linear', 'constant'))
        rows[fl] = {'S_hill': h.S, 'S_linear': lin.S, 'yfix_constant': c.yfix,
                    'yfix_linear': lin.yfix, 'yfix_hill': h.yfix}
        ok &= abs(h.S) < abs(lin.S)
        lower &= h.yfix < lin.yfix < c.yfix
    return _check(
        'claim3_ordering', 'Hill Fv is more stable (smaller |S|) than linear Fv in every Fl row '
        'of Table 2, and both lower the optimal height', bool(ok and lower),
        '; '.join(f'Fl {fl}: |S| {abs(r["S_hill"]):.2f} (Hill) < {abs(r["S_linear"]):.2f} '
                  f'(linear), yfix {r["yfix_hill"]:.4f} < {r["yfix_linear"]:.4f} < '
                  f'{r["yfix_constant"]:.4f} m' for fl, r in rows.items()) + '.', rows)


def ordering_seeds(study) -> dict:
    if study is None:
        return _check('claim3_seeds', 'Hill Fv more stable than linear Fv in every Fl row across '
                      'GA seeds (rank test)', None, 'Not run: add --seeds N.', {},
                      'hop-ros reproduce --seeds 20')
    from hop_ros.seed_study import ordering, ranges
    o, r = ordering(study), ranges(study)
    holds = all(v['hill_more_stable'] for v in o.values())
    text = '; '.join(
        f'Fl {fl}: |S| Hill {abs(r[v["hill"]]["S_max"]):.2f} ... {abs(r[v["hill"]]["S_min"]):.2f}'
        f', linear {abs(r[v["linear"]]["S_max"]):.2f} ... {abs(r[v["linear"]]["S_min"]):.2f}, '
        f'U = {v["U"]:.0f}, p = {v["p_value"]:.1e}'
        f'{", ranges disjoint" if not v["ranges_overlap"] else ", ranges overlap"}'
        for fl, v in o.items())
    return _check('claim3_seeds', f'Hill Fv more stable than linear Fv in every Fl row across '
                  f'{len(study.seeds)} GA seeds (one-sided Mann-Whitney U on |S|, p < 0.01)',
                  holds, text + '.', o, f'hop-ros reproduce --seeds {len(study.seeds)}')


# --- Table 3 ---------------------------------------------------------------------------------

def readings_findings(rep) -> dict:
    if not rep.readings:
        return _check('table3_readings', 'Which reading of the mean pattern gives which published '
                      'Table 3 finding', None, 'Readings not computed.', {})
    found = rep.readings_findings()
    both = [n for n, f in found.items() if f['fv_constant_rows_unstable']
            and f['fv_linear_hill_rows_stable']]
    consistent = [n for n in both if found[n]['table2_fv_constant_optimum_at_2hz']]
    return _check(
        'table3_readings', 'Table 3 as published (Fv-constant rows unstable, all others stable) '
        'needs a reading: which ones give it, and which also keep Table 2\'s f = 2 Hz', True,
        f'Fv-constant unstable and all Fv-linear/Hill stable under: {", ".join(both) or "none"}; '
        f'of these, consistent with Table 2\'s Fv-constant f = 2 Hz: '
        f'{", ".join(consistent) or "none"}.', found)


def clamp_never_acts(rep, params) -> dict:
    y0s = np.linspace(*RETURN_MAP_RANGE, 20)
    free = params.replace(ground_clamp=False)
    worst = 0.0
    for fl, fv in MODELS:
        for genes in (rep.patterns[_k(fl, fv)].genes, rep.mean.genes):
            a = return_map(fl, fv, genes, y0s, params)
            b = return_map(fl, fv, genes, y0s, free)
            d = np.abs(a - b)
            worst = max(worst, float(np.nanmax(d)) if np.any(np.isfinite(d)) else 0.0)
    return _check('ground_clamp', 'The muscle force never goes negative for the committed '
                  'patterns, so the ground clamp never acts', worst == 0.0,
                  f'Return maps with and without the clamp differ by at most {worst:.1e} m '
                  f'(nine optimal patterns and the mean, 1.01 ... 1.20 m).', {'max_diff': worst})


def second_fixed_point(rep) -> dict:
    """The independent reimplementation saw a second fixed point near the ground for
    M[hill,hill]; every fixed point in 1.0 ... 1.3 m of our maps is listed."""
    multi = {}
    for name, table in (('table2', rep.table2), ('table3', rep.table3)):
        for k, a in table.items():
            if len(a.fixed_points) > 1:
                multi[f'{name} M[{k}]'] = [p.to_dict() for p in a.fixed_points]
    hh = [p.y for p in rep.table2['hill,hill'].fixed_points]
    near_ground = [y for y in hh if y < 1.02]
    text = (f'M[hill,hill] (committed pattern) has fixed points at '
            f'{", ".join(f"{y:.4f}" for y in hh)} m in 1.0 ... 1.3 m. ')
    text += ('Maps with more than one: ' + '; '.join(
        f'{k}: ' + ', '.join(f'{p["y"]:.4f} m (S = {p["S"]:.2f})' for p in v)
        for k, v in multi.items()) + '.') if multi else \
        'Every Table 2 and Table 3 map has a single fixed point there.'
    return _check('second_fixed_point', 'M[hill,hill] has a second fixed point near the ground '
                  '(~1.0096 m) besides ~1.071 m, as the independent reimplementation saw with its '
                  'own pattern', bool(near_ground), text, {'multiple': multi, 'hill_hill': hh})


def triggers_check(triggers) -> list[dict]:
    if triggers is None:
        return [_check('section_4_1_triggers', 'Section 4.1: stability originates from the '
                       'force-velocity relation, not from the pattern', None,
                       'Not run: add --triggers.', {}, 'hop-ros reproduce --triggers')]
    mean = triggers['mean']
    fvc = {k: v['stable_under'] for k, v in mean.items() if k.endswith(',constant]')}
    oth = {k: v['stable_under'] for k, v in mean.items() if not k.endswith(',constant]')}
    opt = {k: v['stable_under'] for k, v in triggers['optimal'].items()}
    dets = {f'{part} {k}': v['clock'].get('determinant') for part in ('optimal', 'mean')
            for k, v in triggers[part].items() if k.endswith(',constant]')}
    worst_apex = max(abs(v['clock']['checks']['apex_difference'])
                     for part in ('optimal', 'mean') for v in triggers[part].values()
                     if v['clock'].get('checks', {}).get('apex_difference') is not None)
    worst_td = max(abs(v['clock']['checks']['touchdown_difference'])
                   for part in ('optimal', 'mean') for v in triggers[part].values()
                   if v['clock'].get('checks', {}).get('touchdown_difference') is not None)
    fv_never_clock = all('clock' not in s for s in fvc.values())
    verdicts = {f'{part} {k}': v['clock'].get('verdict') for part in ('optimal', 'mean')
                for k, v in triggers[part].items() if k.endswith(',constant]')}
    fvc_apex = all('apex' in s for s in fvc.values())
    others_clock = [v['clock'] for part in ('optimal', 'mean') for k, v in triggers[part].items()
                    if not k.endswith(',constant]')]
    flip = all(c.get('verdict') == 'unstable' and min(m[0] for m in c['multipliers']) < -1
               for c in others_clock)
    # The paper's claim as a trigger test: stable under every trigger iff Fv is linear or Hill.
    fv_always = all(set(s) == {'apex', 'touchdown', 'clock'} for s in oth.values())
    fvc_never = all(not s for s in fvc.values())
    text = ('Mean pattern, stable under: ' + '; '.join(f'{k} {", ".join(v) or "none"}'
                                                      for k, v in {**fvc, **oth}.items())
            + '. Optimal patterns: ' + '; '.join(f'{k} {", ".join(v) or "none"}'
                                                 for k, v in opt.items()) + '. ')
    if fvc_apex:
        text += ('With the mean pattern every Fv-constant model is stable under the apex trigger: '
                 'the timing of the pattern against the hop stabilises it without any Fv. ')
    text += ('On the free clock no Fv-constant map is stable: they are ' + ' or '.join(
        sorted({v for v in verdicts.values() if v})) + ', with det J = 1. ')
    if flip:
        text += ('Every Fv-linear/Hill model, with its optimal pattern and with the mean, is '
                 'unstable on the clock through a multiplier below -1: their stability needs the '
                 'pattern to be restarted by the hop (apex or touch-down).')
    out = [_check(
        'section_4_1_triggers', 'Section 4.1 ("the stabilizing effect rather originates from the '
        'force-velocity relation than from the shape of the activation pattern") as a trigger '
        'test on the mean pattern: every Fv-linear/Hill model is stable under all three triggers '
        'and no Fv-constant model under any', bool(fv_always and fvc_never), text,
        {'mean': {**fvc, **oth}, 'optimal': opt, 'clock_verdicts_fv_constant': verdicts,
         'fv_constant_never_stable_on_the_clock': fv_never_clock,
         'fv_linear_hill_unstable_on_the_clock_by_flip': flip},
        'hop-ros reproduce --triggers'),
        _check(
        'clock_cross_checks', "The clock's Jacobian reproduces the apex trigger's S (its [0][0] "
        'entry) and the touch-down trigger\'s S (J00 - J01 / (g t_td)) at the same orbit; for '
        'Fv constant the clock map preserves area (det J = 1: a periodically forced conservative '
        'system cannot be asymptotically stable)',
        worst_apex < 1e-6 and worst_td < 1e-5 and all(
            d is None or abs(d - 1) < 1e-5 for d in dets.values()),
        f'Largest |J00 - S_apex| {worst_apex:.1e}, |J00 - J01/(g t_td) - S_touchdown| '
        f'{worst_td:.1e}; det J of the Fv-constant clock maps: '
        + ', '.join(f'{d:.6f}' for d in dets.values() if d is not None) + '.',
        {'apex': worst_apex, 'touchdown': worst_td, 'determinants': dets},
        'hop-ros reproduce --triggers')]
    return out


def model_choice_checks(choices: list[dict]) -> dict:
    by = {c['choice']: c for c in choices}
    widths = {k: abs(v['value'] - v['paper']) for k, v in by.items()
              if k.startswith('fl_hill_width')}
    best = min(widths, key=widths.get)
    cel_half = abs(by['CEL reading=half']['value'] - by['CEL reading=half']['paper'])
    cel_full = abs(by['CEL reading=full']['value'] - by['CEL reading=full']['paper'])
    f_apex = by['fitness_height=apex']['value']
    holds = best == 'fl_hill_width=touchdown_0.8' and cel_half < cel_full and \
        abs(f_apex - 2.0) < 1e-6
    return _check('model_choices', 'The defaults are the readings closest to the paper: '
                  'fl_hill_width=touchdown_0.8, fitness_height=apex, CEL reading half', holds,
                  f'closest Hill width: {best} ({1e3 * widths[best]:.1f} mm from 1.137 m); CEL '
                  f'half {cel_half:.3f} vs full {cel_full:.3f} from the paper; fitness apex '
                  f'gives f = {f_apex:.4f} Hz, hop {by["fitness_height=hop"]["value"]:.4f} Hz.',
                  {'hill_width_error_m': widths, 'cel_error': {'half': cel_half,
                                                               'full': cel_full}})


def check_all(rep, paper, choices, params, study=None, triggers=None) -> list[dict]:
    checks = [fv_constant_rows(rep, paper), full_activation(rep, params),
              performance_and_f(rep, paper, study), ordering_committed(rep),
              ordering_seeds(study), gene_sensitivity(rep, params),
              mean_pattern_mechanism(rep, params, study), readings_findings(rep),
              model_choice_checks(choices), clamp_never_acts(rep, params),
              second_fixed_point(rep)]
    checks += triggers_check(triggers)
    return checks


def format_checks(checks: list[dict]) -> str:
    lines = ['Explanations checked by computation:']
    for c in checks:
        mark = {True: 'holds', False: 'DOES NOT HOLD', None: 'not run'}[c['holds']]
        lines.append(f'- [{mark}] {c["id"]}: {c["claim"]}')
        lines.append(f'    {c["finding"]}')
    return '\n'.join(lines)
