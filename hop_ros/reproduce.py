"""Tables 2 and 3 of the paper from our patterns, side by side with the published values, and
Table 3 under the four readings of its mean pattern (``hop_ros.readings``)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from hop_ros.files import json_safe
from hop_ros.model.activation import N_GENES, Pattern, load_pattern, save_pattern
from hop_ros.model.analysis import PatternAnalysis, analyze_pattern
from hop_ros.model.ga import mean_pattern, optimize_pattern
from hop_ros.model.muscle import LAWS, MODELS, model_key, table_key as key
from hop_ros.model.params import Params
from hop_ros.paths import config_dir, pattern_path
from hop_ros.readings import (READING_TEXT, READINGS, ReadingResult, analyze_reading, findings,
                              reading_params, six_patterns)

MEAN_PATTERN_FILE = 'mean.yaml'


def paper_tables() -> dict:
    from hop_ros.safe_yaml import load_file

    data = load_file(config_dir() / 'paper_tables.yaml', what='table file')
    return {'table2': data['table2_optimal_activation'],
            'table3': data['table3_mean_activation']}


@dataclass
class Reproduction:
    patterns: dict[str, Pattern]
    mean: Pattern
    table2: dict[str, PatternAnalysis]
    table3: dict[str, PatternAnalysis]
    readings: dict[str, ReadingResult] = field(default_factory=dict)
    params: Params = field(default_factory=Params)

    def readings_findings(self) -> dict:
        return findings(self.readings, {r: fv_constant_optimum_f(r, self)
                                        for r in self.readings})

    def readings_six(self) -> dict:
        """Per reading, the Table 2 analysis of its six Fv-linear/Hill patterns (yfix, S, f, P)."""
        out = {}
        for name, res in self.readings.items():
            p = reading_params(name, self.params)
            rows = {}
            for k, pat in res.six.items():
                a = (self.table2[k] if name == 'hold' else
                     analyze_pattern(pat.fl, pat.fv, pat.genes, pat.release_height, p,
                                     grid_step=pat.grid_step))
                rows[f'M[{k}]'] = {'yfix': a.yfix, 'S': a.S, 'f': a.f, 'P': a.P}
            out[name] = json_safe(rows)
        return out

    def to_dict(self) -> dict:
        d = {'table2': {k: a.to_dict() for k, a in self.table2.items()},
             'table3': {k: a.to_dict() for k, a in self.table3.items()},
             'mean_pattern': self.mean.to_dict()}
        if self.readings:
            d['table3_readings'] = {n: r.cells() for n, r in self.readings.items()}
            six = self.readings_six()
            found = self.readings_findings()
            d['table3_readings_detail'] = {
                n: {'what': READING_TEXT[n], 'findings': found[n],
                    'mean_pattern': [float(g) for g in r.mean.activation],
                    'six_patterns': six[n], 'cells': r.detail()}
                for n, r in self.readings.items()}
        return d


def optimal_patterns(optimize: bool = False, seed: int = 0, repetitions: int = 3,
                     params: Params | None = None, progress: bool | None = None,
                     save_dir: Path | None = None, unconstrained: str = 'hold'
                     ) -> dict[str, Pattern]:
    """The nine optimal patterns: committed ones, or re-optimised (best of ``repetitions``)."""
    patterns = {}
    for fl, fv in MODELS:
        if optimize:
            pat = optimize_pattern(fl, fv, seed=seed, repetitions=repetitions, params=params,
                                   progress=progress, unconstrained=unconstrained)
            if save_dir is not None:
                save_pattern(pat, Path(save_dir) / f'{fl}_{fv}.yaml')
        else:
            pat = load_pattern(pattern_path(fl, fv))
        patterns[key(fl, fv)] = pat
    return patterns


def the_mean_pattern(patterns: dict[str, Pattern]) -> Pattern:
    """Section 3.3: the mean of the six optimal patterns of the Fv-linear/Hill models."""
    six = [patterns[key(fl, fv)] for fl, fv in MODELS if fv != 'constant']
    return mean_pattern(six)


def reproduce(optimize: bool = False, seed: int = 0, repetitions: int = 3,
              params: Params | None = None, progress: bool | None = None,
              save_dir: Path | None = None, unconstrained: str = 'hold',
              readings: bool | None = None) -> Reproduction:
    """Tables 2 and 3 from the committed patterns, or from new GA runs (``optimize``).

    readings: also Table 3 under the four readings (default: yes for the committed patterns; with
    ``optimize`` only if asked, since the keep and fitness_hop readings then re-run the GA for
    six models each). They need the hold reading's patterns, so ``unconstrained='keep'`` skips
    them (its Table 3 is the keep reading).
    """
    params = params or Params()
    if readings is None:
        readings = not optimize
    patterns = optimal_patterns(optimize, seed, repetitions, params, progress, save_dir,
                                unconstrained)
    mean = the_mean_pattern(patterns)
    if save_dir is not None:
        save_pattern(mean, Path(save_dir) / MEAN_PATTERN_FILE)
    table2 = {k: analyze_pattern(p.fl, p.fv, p.genes, p.release_height, params,
                                 grid_step=p.grid_step) for k, p in patterns.items()}
    table3 = {key(fl, fv): analyze_pattern(fl, fv, mean.genes, mean.release_height, params,
                                           grid_step=mean.grid_step) for fl, fv in MODELS}
    rep = Reproduction(patterns, mean, table2, table3, params=params)
    if readings and unconstrained == 'hold':
        for name in READINGS:
            six = six_patterns(name, patterns, optimize=optimize, seed=seed,
                               repetitions=repetitions, params=params, progress=progress,
                               save_dir=save_dir)
            rep.readings[name] = (analyze_reading(name, six, params) if name != 'hold' else
                                  ReadingResult('hold', six, mean, table3,
                                                _bands(mean, params)))
    return rep


def _bands(mean: Pattern, params: Params) -> dict:
    from hop_ros.readings import neutral_band
    return {key(fl, fv): (neutral_band(fl, fv, mean.genes, params, grid_step=mean.grid_step)
                          if fv == 'constant' else None) for fl, fv in MODELS}


def best_constant_activation_f(fl: str, fv: str, params: Params) -> float:
    """f [Hz] of the best A = 1 cycle under ``params``' fitness (the Fv-constant optimum the
    paper reports as full activation)."""
    from scipy.optimize import minimize_scalar

    from hop_ros.model.analysis import performance
    from hop_ros.model.batch import simulate_cycles

    ones = [1.0] * N_GENES

    def neg_p(y: float) -> float:
        r = simulate_cycles(fl, fv, ones, y, params)
        return -float(performance(r.y1[0], r.T[0], params))

    best = minimize_scalar(neg_p, bounds=(1.001, 1.3), method='bounded', options={'xatol': 1e-9})
    return 1.0 / float(simulate_cycles(fl, fv, ones, best.x, params).T[0])


def fv_constant_optimum_f(reading: str, rep: Reproduction) -> dict[str, float]:
    """f of the Fv-constant optima a reading implies for Table 2: the committed ones, or for
    fitness_hop the best full-activation cycle under that fitness."""
    if reading != 'fitness_hop':
        return {model_key(fl, 'constant'): float(rep.table2[key(fl, 'constant')].f) for fl in LAWS}
    p = reading_params(reading, rep.params)
    return {model_key(fl, 'constant'): best_constant_activation_f(fl, 'constant', p) for fl in LAWS}


def _fmt(x, spec: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return '-'
    return format(x, spec)


def format_tables(rep: Reproduction) -> str:
    """Both tables as text, ours beside the paper's (ours / paper)."""
    paper = paper_tables()
    lines = []
    cols = ('yfix', '.4f'), ('S', '.2f'), ('CEL', '.3f'), ('f', '.2f'), ('P', '.4f')
    for name, ours, theirs, title in (
            ('table2', rep.table2, paper['table2'], 'Table 2: optimal activation'),
            ('table3', rep.table3, paper['table3'], 'Table 3: mean activation')):
        lines.append(f'{title}   (each cell: ours / paper)')
        header = f'{"model":<20}' + ''.join(f'{c:>17}' for c, _ in cols) + '   stable  converges'
        lines.append(header)
        for k, a in ours.items():
            p = theirs.get(k, {})
            cells = []
            for c, spec in cols:
                mine = getattr(a, c)
                # The paper's numbers as published (their own precision).
                cells.append(f'{_fmt(mine, spec) + " / " + _fmt(p.get(c), "g"):>17}')
            pub_stable = p.get('stable', p.get('S') is not None and abs(p.get('S', 2)) < 1)
            stable = f'{"yes" if a.stable else "no"}/{"yes" if pub_stable else "no"}'
            conv = 'all' if a.converges_from['all'] else \
                f'{sum(a.converges_from["converged"])}/{len(a.converges_from["converged"])}'
            lines.append(f'{"M[" + k + "]":<20}' + ''.join(cells) + f'   {stable:>7}  {conv:>9}')
        lines.append('')
    return '\n'.join(lines)


def model_choices(params: Params | None = None) -> list[dict]:
    """What each named reading of the paper's ambiguities (docs/model.md) gives, against the
    published number."""
    from hop_ros.model.analysis import cel
    from hop_ros.model.ga import full_activation_candidate
    from hop_ros.model.params import FL_HILL_WIDTHS

    params = params or Params()
    paper = paper_tables()['table2']
    rows = []
    for reading in FL_HILL_WIDTHS:
        cand = full_activation_candidate('hill', 'constant', params.replace(fl_hill_width=reading))
        rows.append({'choice': f'fl_hill_width={reading}',
                     'measure': 'M[hill,constant] yfix, A = 1 (m)',
                     'value': cand.y0, 'paper': paper['hill,constant']['yfix']})
    for height in ('apex', 'hop'):
        p = params.replace(fitness_height=height)
        rows.append({'choice': f'fitness_height={height}',
                     'measure': 'M[constant,constant] best f, A = 1 (Hz)',
                     'value': best_constant_activation_f('constant', 'constant', p),
                     'paper': paper['constant,constant']['f']})
    pat = load_pattern(pattern_path('hill', 'hill'))
    for reading in ('half', 'full'):
        rows.append({'choice': f'CEL reading={reading}',
                     'measure': 'M[hill,hill] CEL at the committed pattern',
                     'value': cel('hill', 'hill', pat.genes, pat.release_height, params,
                                  reading=reading),
                     'paper': paper['hill,hill']['CEL']})
    return rows


def format_choices(rows: list[dict]) -> str:
    lines = ['Model choices (docs/model.md ambiguities): each named reading against the paper']
    for r in rows:
        lines.append(f'  {r["choice"]:<28} {r["measure"]:<44} {r["value"]:.4f}   '
                     f'paper {r["paper"]}')
    return '\n'.join(lines)


# --- the studies behind the results page (issue 12) ----------------------------------------

# Sensitivity sweeps for the docs: the Fv slope of each law, over the three Fl rows.
SWEEP_SPECS = {'mu': ('linear', 0.05, 0.6), 'vmax': ('hill', -10.0, -1.75)}


@dataclass
class Studies:
    """Everything `hop-ros reproduce` computed besides the tables."""

    choices: list[dict]
    checks: list[dict]
    seed_study: object | None = None           # seed_study.SeedStudy
    triggers: dict | None = None               # trigger_study.trigger_study
    sweeps: dict | None = None                 # {param: {'fixed': [...], 'reoptimized': [...]}}

    def to_dict(self) -> dict:
        d: dict = {'model_choices': self.choices, 'explanations': self.checks}
        if self.seed_study is not None:
            d['seed_study'] = self.seed_study.to_json()
            d['seed_study_detail'] = self.seed_study.detail()
        if self.triggers is not None:
            d['triggers'] = self.triggers
        if self.sweeps is not None:
            d['sweeps'] = {p: {kind: [r.to_dict() for r in rs] for kind, rs in v.items()}
                           for p, v in self.sweeps.items()}
        return json_safe(d)


def run_sweeps(points: int = 50, reoptimized_points: int = 6, params: Params | None = None,
               jobs: int | None = None, progress: bool | None = None) -> dict:
    """S, yfix, CEL, f against mu (the Fv-linear models) and vmax (the Fv-Hill models): the
    committed pattern fixed at ``points`` values, the GA re-run at ``reoptimized_points``."""
    import numpy as np

    from hop_ros.sweep import sweep

    out = {}
    for param, (fv, lo, hi) in SWEEP_SPECS.items():
        fixed, reopt = [], []
        for fl in LAWS:
            fixed.append(sweep(fl, fv, param, np.linspace(lo, hi, points), params=params,
                               jobs=jobs, progress=progress))
            if reoptimized_points:
                reopt.append(sweep(fl, fv, param, np.linspace(lo, hi, reoptimized_points),
                                   reoptimize=True, params=params, jobs=jobs,
                                   progress=progress))
        out[param] = {'fixed': fixed, 'reoptimized': reopt}
    return out


def run_studies(rep: Reproduction, seeds: int = 0, triggers: bool = False,
                sweeps: bool = False, sweep_points: int = 50, reoptimized_points: int = 6,
                jobs: int | None = None, progress: bool | None = None) -> Studies:
    from hop_ros.explanations import check_all

    choices = model_choices(rep.params)
    study = None
    if seeds:
        from hop_ros.seed_study import run_seed_study
        study = run_seed_study(seeds, rep.params, progress=progress)
    trig = None
    if triggers:
        from hop_ros.trigger_study import trigger_study
        trig = trigger_study(rep.patterns, rep.mean, rep.params)
    sw = run_sweeps(sweep_points, reoptimized_points, rep.params, jobs, progress) \
        if sweeps else None
    checks = check_all(rep, paper_tables(), choices, rep.params, study, trig)
    return Studies(choices, checks, study, trig, sw)


def study_figures(rep: Reproduction, studies: Studies, out_dir: Path) -> dict[str, Path]:
    """The figures of the studies that ran, keyed by name."""
    from hop_ros import figures

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    if rep.readings:
        paths['readings'] = figures.figure_readings(out_dir / 'table3_readings.png',
                                                    rep.readings, rep.params)
    if studies.seed_study is not None:
        paper = paper_tables()['table2']
        paths['seeds'] = figures.figure_seed_study(
            out_dir / 'seed_study_S.png', studies.seed_study,
            {f'M[{k}]': a.S for k, a in rep.table2.items()},
            {f'M[{k}]': v.get('S') for k, v in paper.items()})
    if studies.triggers is not None:
        paths['clock'] = figures.figure_clock_multipliers(out_dir / 'clock_multipliers.png',
                                                          studies.triggers)
    if studies.sweeps is not None:
        defaults = Params()
        for param, v in studies.sweeps.items():
            paths[f'sweep_{param}'] = figures.figure_sweeps(
                out_dir / f'sweep_S_{param}.png', v['fixed'], v['reoptimized'],
                getattr(defaults, param))
    return paths
