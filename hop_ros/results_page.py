"""docs/results.md: the paper reproduced, as one page that `hop-ros reproduce --results` writes.

Everything on the page is computed by the run that writes it (tables, readings, checks, studies,
figures); the only fixed text is the description of the options and of what each section shows.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from hop_ros.files import atomic_write_text

OPTIONS = [
    ('`fl_hill_width`', '`touchdown_0.8`: width scaled so Fl(L0) = 0.8, as the text says',
     '`literal` (Fl(L0) = 0.637), `w_absolute` (w in metres, 0.720)'),
    ('`fitness_height`', '`apex`: P = y1 w(T)', '`hop`: P = (y1 - L0) w(T), the text\'s h'),
    ('CEL reading (`analysis.cel(reading=)`)', '`half`: 1 - D/(Dmax/2), D = sum of the absolute '
     'lobe areas', '`full`: 1 - D/Dmax'),
    ('`ground_clamp`', '`true`: ground force = max(Fm, 0)', '`false`'),
    ('genes outside stance (`optimize_pattern(unconstrained=)`)', '`hold`: set to the nearest '
     'gene the stance used', '`keep`: the GA\'s random values'),
    ('full-activation candidate (`optimize_pattern(full_activation=)`)', 'on: A = 1 at its '
     'T = 0.5 s height competes on the same fitness', 'off'),
    ('Table 3 reading (`hop_ros.readings`)', '`hold` (the committed patterns)',
     '`keep`, `max_to_contact_end`, `fitness_hop`'),
    ('pattern trigger (`hop_ros.model.trigger`)', '`apex` (the paper)',
     '`touchdown`, `clock`'),
]


def _f(x, spec: str = '.4f') -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return '-'
    return format(x, spec)


def _rel(path: Path, page: Path) -> str:
    return os.path.relpath(Path(path).resolve(), Path(page).resolve().parent).replace(os.sep, '/')


def _mark(holds) -> str:
    return {True: 'holds', False: '**does not hold**', None: 'not run'}[holds]


def _tables(rep, paper, study) -> list[str]:
    from hop_ros.seed_study import ranges
    rng = ranges(study) if study is not None else {}
    out = []
    for name, ours, theirs, title in (
            ('table2', rep.table2, paper['table2'], 'Table 2: optimal activation'),
            ('table3', rep.table3, paper['table3'], 'Table 3: mean activation (hold reading)')):
        out += [f'### {title}', '']
        seed_col = study is not None and (name == 'table2' or bool(study.table3))
        head = '| model | yfix [m] | S | ' + (f'S over {len(study.seeds)} seeds | '
                                              if seed_col else '') + \
            'CEL | f [Hz] | P | stable | converges |'
        out += [head, '|' + '---|' * (head.count('|') - 1)]
        for k, a in ours.items():
            p = theirs.get(k, {})
            pub_stable = p.get('stable', p.get('S') is not None and abs(p.get('S', 2)) < 1)
            conv = 'all' if a.converges_from['all'] else \
                f'{sum(a.converges_from["converged"])}/{len(a.converges_from["converged"])}'
            cells = [f'M[{k}]', f'{_f(a.yfix)} / {_f(p.get("yfix"), "g")}',
                     f'{_f(a.S, "+.2f")} / {_f(p.get("S"), "g")}']
            if seed_col and name == 'table2':
                r = rng.get(f'M[{k}]', {})
                cells.append(f'{_f(r.get("S_min"), "+.2f")} ... {_f(r.get("S_max"), "+.2f")}')
            elif seed_col:
                t3 = study.table3[f'M[{k}]']
                S = [x for x in t3['S'] if x is not None]
                cells.append((f'{min(S):+.2f} ... {max(S):+.2f}' if S else '-') +
                             f' ({sum(t3["stable"])}/{len(t3["stable"])} stable in range)')
            cells += [f'{_f(a.CEL, ".3f")} / {_f(p.get("CEL"), "g")}',
                      f'{_f(a.f, ".2f")} / {_f(p.get("f"), "g")}',
                      f'{_f(a.P)} / {_f(p.get("P"), "g")}',
                      f'{"yes" if a.stable else "no"} / {"yes" if pub_stable else "no"}', conv]
            out.append('| ' + ' | '.join(cells) + ' |')
        out.append('')
    if study is not None and study.table3:
        out.append('The seed columns: Table 2 over the seed study\'s GA runs; Table 3 from the mean '
                   'of each seed\'s six Fv-linear/Hill patterns (a fixed point counts as stable '
                   'in range under the readings\' criterion below).')
        out.append('')
    out.append('Each cell: ours / paper. S is the committed pattern\'s slope at its primary fixed '
               'point (the one its release height leads to), "stable" means \\|S\\| < 1 there '
               'wherever it lies; "converges": release heights 1.01 ... 1.20 m from which the '
               'iterated map reaches a stable fixed point. The readings below also ask that the '
               'fixed point lie inside the paper\'s 1.01 ... 1.20 m.')
    out.append('')
    return out


def _readings(rep, found, figs, page) -> list[str]:
    from hop_ros.readings import READING_TEXT
    names = list(rep.readings)
    out = ['## Table 3 under four readings of the mean pattern', '',
           'What the mean pattern holds outside the six nominal stances is not in the paper, and '
           'it decides the Fv-constant rows. Each reading builds the six Fv-linear/Hill patterns '
           'differently (`hop_ros.readings`; `hop-ros reproduce --json` writes them as '
           '`table3_readings`):', '']
    out += [f'- `{n}`: {READING_TEXT[n]}' for n in names] + ['']
    out += ['Cells: yfix [m] / S / stable (a fixed point with \\|S\\| < 1 inside 1.01 ... '
            '1.20 m that the map reaches); "-" where there is no fixed point in 1.0 ... 1.3 m.',
            '', '| model | ' + ' | '.join(f'`{n}`' for n in names) + ' |',
            '|' + '---|' * (len(names) + 1)]
    for k in rep.readings[names[0]].cells():
        row = [k]
        for n in names:
            c = rep.readings[n].cells()[k]
            row.append(f'{_f(c["yfix"])} / {_f(c["S"], "+.2f")} / '
                       f'{"yes" if c["stable"] else "no"}')
        out.append('| ' + ' | '.join(row) + ' |')
    out += ['', '| published finding | ' + ' | '.join(f'`{n}`' for n in names) + ' |',
            '|' + '---|' * (len(names) + 1)]
    for label, key in (('Fv-constant rows unstable', 'fv_constant_rows_unstable'),
                       ('all Fv-linear/Hill rows stable', 'fv_linear_hill_rows_stable'),
                       ('Hill Fv more stable than linear in every Fl row',
                        'hill_fv_more_stable_in_every_fl_row'),
                       ("Table 2's Fv-constant optimum at f = 2 Hz",
                        'table2_fv_constant_optimum_at_2hz')):
        out.append(f'| {label} | ' + ' | '.join('yes' if found[n][key] else 'no'
                                                 for n in names) + ' |')
    fs = {n: found[n]['table2_fv_constant_optimum_f'] for n in names}
    out += ['', "f of the Fv-constant optima each reading implies for Table 2: " + '; '.join(
        f'`{n}` ' + ', '.join(f'{v:.2f}' for v in fs[n].values()) + ' Hz' for n in names) + '.',
        '']
    six = rep.readings_six()
    out += ['The six optimal patterns of each reading (yfix m / S / f Hz):', '',
            '| model | ' + ' | '.join(f'`{n}`' for n in names) + ' |',
            '|' + '---|' * (len(names) + 1)]
    for k in six[names[0]]:
        out.append(f'| {k} | ' + ' | '.join(
            f'{_f(six[n][k]["yfix"])} / {_f(six[n][k]["S"], "+.2f")} / {_f(six[n][k]["f"], ".2f")}'
            for n in names) + ' |')
    out.append('')
    if 'readings' in figs:
        out += [f'![Table 3 readings]({_rel(figs["readings"], page)})', '']
    return out


def _check_block(c) -> list[str]:
    return [f'**{c["id"]}** ({_mark(c["holds"])}): {c["claim"]}.', '',
            f'{c["finding"]}', '', f'Command: `{c["command"]}`', '']


def _step_spread(triggers) -> float | None:
    """Largest change of S (or of a clock multiplier) between finite-difference steps 1e-4, 1e-5
    and 1e-6 over the trigger study, or None without it."""
    if triggers is None:
        return None
    spreads = [v[t].get('multiplier_step_spread') for part in triggers.values()
               for v in part.values() for t in ('apex', 'touchdown')]
    spreads += [v['clock'].get('step_spread') for part in triggers.values() for v in part.values()]
    spreads = [x for x in spreads if x is not None]
    return max(spreads) if spreads else None


def _seeds(study, figs, page, triggers=None) -> list[str]:
    from hop_ros.seed_study import CHECKPOINTS, ga_convergence, ordering, ranges
    r, o = ranges(study), ordering(study)
    out = ['## S with its uncertainty: the seed study', '',
           f'Every model optimised with {len(study.seeds)} GA seeds ({study.seeds[0]} ... '
           f'{study.seeds[-1]}, one run each, the committed pipeline: full-activation candidate, '
           f'unconstrained genes held), each analysed like Table 2 '
           f'(`hop-ros reproduce --seeds {len(study.seeds)} --json FILE` writes `seed_study`). '
           + (f'Numerically S is good to {_step_spread(triggers):.0e} (the largest change of a '
              'slope or multiplier between difference steps 1e-4, 1e-5 and 1e-6 in the trigger '
              'study below); the spread here is the GA\'s.' if _step_spread(triggers) is not None
              else 'The spread here is the GA\'s.'), '',
           '| model | S range | S median | yfix range [m] | P range | f range [Hz] | stable |',
           '|---|---|---|---|---|---|---|']
    for k, v in r.items():
        out.append(f'| {k} | {_f(v["S_min"], "+.3f")} ... {_f(v["S_max"], "+.3f")} | '
                   f'{_f(v["S_median"], "+.3f")} | {_f(v["yfix_min"])} ... {_f(v["yfix_max"])} '
                   f'| {_f(v["P_min"])} ... {_f(v["P_max"])} | {_f(v["f_min"], ".3f")} ... '
                   f'{_f(v["f_max"], ".3f")} | {v["stable"]} |')
    out += ['', 'Ordering of Hill against linear Fv in each Fl row (one-sided Mann-Whitney U '
            'test on \\|S\\|, H1: \\|S\\| of Hill Fv is smaller):', '',
            '| Fl | U | p | P(\\|S_hill\\| < \\|S_linear\\|) | max \\|S\\| Hill | '
            'min \\|S\\| linear | ranges |', '|---|---|---|---|---|---|---|']
    for fl, v in o.items():
        out.append(f'| {fl} | {v["U"]:.0f} | {v["p_value"]:.2g} | {v["P_hill_smaller"]:.3f} | '
                   f'{v["abs_S_hill_max"]:.3f} | {v["abs_S_linear_min"]:.3f} | '
                   f'{"overlap" if v["ranges_overlap"] else "disjoint"} |')
    conv = ga_convergence(study)
    out += ['', 'A GA stopped early: f [Hz] of the best individual after n generations (range '
            'over the seeds; the random stream of a shorter run is the same):', '',
            '| model | ' + ' | '.join(f'n = {g}' for g in CHECKPOINTS) + ' |',
            '|' + '---|' * (len(CHECKPOINTS) + 1)]
    for k, d in conv.items():
        out.append(f'| {k} | ' + ' | '.join(f'{d[str(g)][0]:.2f} ... {d[str(g)][1]:.2f}'
                                             for g in CHECKPOINTS) + ' |')
    out.append('')
    if 'seeds' in figs:
        out += [f'![S across seeds]({_rel(figs["seeds"], page)})', '']
    return out


def _trigger_cell(c, trigger) -> str:
    if trigger == 'clock':
        if 'moduli' not in c:
            return 'no fixed point'
        vals = ', '.join(f'{m[0]:+.3f}{m[1]:+.3f}i' if abs(m[1]) > 1e-9 else f'{m[0]:+.3f}'
                         for m in c['multipliers'])
        return f'{vals} ({c["verdict"]})'
    if c['yfix'] is None:
        return 'no fixed point'
    if c['identity']:
        return 'identity, S = 1'
    return f'{c["yfix"]:.4f} m, S = {c["S"]:+.3f} ({"stable" if c["stable"] else "not stable"})'


def _triggers(tr, checks, figs, page) -> list[str]:
    out = ['## Trigger timing: the test of section 4.1', '',
           'The pattern starts at the apex (the paper), is reset at touch-down to the pattern '
           'time of the nominal touch-down, or runs on a free clock with the period of the '
           'nominal cycle (`hop_ros.model.trigger`; all three share the apex-triggered periodic '
           'hop). Apex and touch-down: the 1-D return map, its fixed point and slope; clock: the '
           '2-D map (apex height, phase of the clock at the apex) and its Floquet multipliers, '
           'the eigenvalues of its Jacobian by central differences (step 1e-5; the largest '
           'change over steps 1e-4 and 1e-6 is in the JSON as `step_spread`). '
           '`hop-ros analyze PATTERN --trigger apex|touchdown|clock --json FILE` gives one model; '
           '`hop-ros reproduce --triggers` all nine.', '']
    for part, title in (('mean', 'Mean pattern (Table 3, hold reading)'),
                        ('optimal', 'Optimal patterns (Table 2)')):
        out += [f'### {title}', '', '| model | apex | touch-down | clock multipliers | '
                'stable under |', '|---|---|---|---|---|']
        for k, row in tr[part].items():
            out.append(f'| {k} | {_trigger_cell(row["apex"], "apex")} | '
                       f'{_trigger_cell(row["touchdown"], "touchdown")} | '
                       f'{_trigger_cell(row["clock"], "clock")} | '
                       f'{", ".join(row["stable_under"]) or "none"} |')
        out.append('')
    for c in checks:
        if c['id'] in ('section_4_1_triggers', 'clock_cross_checks'):
            out += _check_block(c)
    if 'clock' in figs:
        out += [f'![Clock multipliers]({_rel(figs["clock"], page)})', '']
    return out


def _sweeps(sw, figs, page) -> list[str]:
    out = ['## Sensitivity to Table 1', '',
           '`hop-ros sweep --fl F --fv F --param NAME --values v1 v2 ... [--reoptimize] '
           '--json FILE --plot FILE` varies one Table 1 value; here S against µ for the three '
           'Fv-linear models and against vmax for the three Fv-Hill models, with the committed '
           'pattern fixed (lines) and with the GA re-run at each value (circles).', '']
    for param, v in sw.items():
        key = f'sweep_{param}'
        rows = []
        for r in v['fixed']:
            stable = [x['value'] for x in r.rows if x['stable']]
            rows.append(f'M[{r.fl},{r.fv}] stable at {len(stable)} of the {len(r.rows)} values '
                        f'{r.rows[0]["value"]:g} ... {r.rows[-1]["value"]:g}'
                        + (f' (from {min(stable):.4g} to {max(stable):.4g})' if stable else ''))
        out += ['- ' + '; '.join(rows) + ' (pattern fixed).', '']
        if key in figs:
            out += [f'![S against {param}]({_rel(figs[key], page)})', '']
    return out


def write_results(path: str | Path, rep, studies, figures: dict, command: str,
                  paper: dict, paper_figures: list[Path] | None = None) -> Path:
    page = Path(path)
    checks = {c['id']: c for c in studies.checks}
    out = ['# hop_ros: the paper reproduced', '',
           f'Generated by `{command}`; do not edit by hand. The model, its parameters and every '
           'reading of the paper\'s ambiguities are described in [model.md](model.md).', '']
    out += ['## Tables 2 and 3', '']
    out += _tables(rep, paper, studies.seed_study)
    out += ['## Model choices', '',
            'Every ambiguity of the paper is a named option; the defaults reproduce the tables. '
            'What each reading gives, against the published number:', '',
            '| choice | measure | ours | paper |', '|---|---|---|---|']
    for c in studies.choices:
        out.append(f'| `{c["choice"]}` | {c["measure"]} | {c["value"]:.4f} | {c["paper"]} |')
    out += ['', '| option | default | alternatives |', '|---|---|---|']
    out += [f'| {a} | {b} | {c} |' for a, b, c in OPTIONS] + ['']
    out += _check_block(checks['model_choices'])
    if rep.readings:
        out += _readings(rep, rep.readings_findings(), figures, page)
        out += _check_block(checks['table3_readings'])
    out += ['## The findings, checked', '',
            'Each explanation is a computation `hop-ros reproduce` runs; "holds" means the '
            'computation supports the statement as worded.', '',
            '### Claim 2, corrected: performance and frequency', '']
    out += _check_block(checks['claim2_performance'])
    out += ['### Claim 4, corrected: why the mean pattern stabilises the Fv-constant models', '']
    out += _check_block(checks['claim4_mean_pattern'])
    out += ['### Every other explanation', '']
    for cid in ('claim1_fv_constant', 'claim1_full_activation', 'claim3_ordering',
                'claim3_seeds', 'claim3_genes', 'ground_clamp', 'second_fixed_point'):
        out += _check_block(checks[cid])
    if studies.seed_study is not None:
        out += _seeds(studies.seed_study, figures, page, studies.triggers)
    if studies.triggers is not None:
        out += _triggers(studies.triggers, studies.checks, figures, page)
    if studies.sweeps is not None:
        out += _sweeps(studies.sweeps, figures, page)
    if paper_figures:
        out += ['## Figures 2-5 of the paper, from our results', '',
                'Figure 2, the muscle laws; Figure 3, the optimal patterns with height and force '
                'over one periodic cycle; Figures 4 and 5, the return maps with optimal and mean '
                'activation (green: stable fixed point, red: not stable).', '']
        out += [f'![{Path(p).stem}]({_rel(p, page)})' for p in paper_figures] + ['']
    return atomic_write_text(page, '\n'.join(out))
