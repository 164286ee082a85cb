"""Tables 2 and 3 of the paper from our patterns, side by side with the published values."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from hop_ros.model.activation import N_GENES, Pattern, load_pattern, save_pattern
from hop_ros.model.analysis import PatternAnalysis, analyze_pattern
from hop_ros.model.ga import mean_pattern, optimize_pattern
from hop_ros.model.muscle import LAWS
from hop_ros.model.params import Params
from hop_ros.paths import config_dir, pattern_path

MODELS = [(fl, fv) for fl in LAWS for fv in LAWS]
MEAN_PATTERN_FILE = 'mean.yaml'


def key(fl: str, fv: str) -> str:
    return f'{fl},{fv}'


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

    def to_dict(self) -> dict:
        return {'table2': {k: a.to_dict() for k, a in self.table2.items()},
                'table3': {k: a.to_dict() for k, a in self.table3.items()},
                'mean_pattern': self.mean.to_dict()}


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
              save_dir: Path | None = None, unconstrained: str = 'hold') -> Reproduction:
    params = params or Params()
    patterns = optimal_patterns(optimize, seed, repetitions, params, progress, save_dir,
                                unconstrained)
    mean = the_mean_pattern(patterns)
    if save_dir is not None:
        save_pattern(mean, Path(save_dir) / MEAN_PATTERN_FILE)
    table2 = {k: analyze_pattern(p.fl, p.fv, p.genes, p.release_height, params,
                                 grid_step=p.grid_step) for k, p in patterns.items()}
    table3 = {key(fl, fv): analyze_pattern(fl, fv, mean.genes, mean.release_height, params,
                                           grid_step=mean.grid_step) for fl, fv in MODELS}
    return Reproduction(patterns, mean, table2, table3)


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
    """What each named reading of MODEL.md's ambiguities gives, against the published number."""
    from scipy.optimize import minimize_scalar

    from hop_ros.model.analysis import cel, performance
    from hop_ros.model.batch import simulate_cycles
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
    ones = [1.0] * N_GENES
    for height in ('apex', 'hop'):
        p = params.replace(fitness_height=height)

        def neg_p(y: float) -> float:
            r = simulate_cycles('constant', 'constant', ones, y, p)
            return -float(performance(r.y1[0], r.T[0], p))

        best = minimize_scalar(neg_p, bounds=(1.001, 1.3), method='bounded',
                               options={'xatol': 1e-9})
        T = float(simulate_cycles('constant', 'constant', ones, best.x, p).T[0])
        rows.append({'choice': f'fitness_height={height}',
                     'measure': 'M[constant,constant] best f, A = 1 (Hz)',
                     'value': 1.0 / T, 'paper': paper['constant,constant']['f']})
    pat = load_pattern(pattern_path('hill', 'hill'))
    for reading in ('half', 'full'):
        rows.append({'choice': f'CEL reading={reading}',
                     'measure': 'M[hill,hill] CEL at the committed pattern',
                     'value': cel('hill', 'hill', pat.genes, pat.release_height, params,
                                  reading=reading),
                     'paper': paper['hill,hill']['CEL']})
    return rows


def format_choices(rows: list[dict]) -> str:
    lines = ['Model choices (MODEL.md ambiguities): each named reading against the paper']
    for r in rows:
        lines.append(f'  {r["choice"]:<28} {r["measure"]:<44} {r["value"]:.4f}   '
                     f'paper {r["paper"]}')
    return '\n'.join(lines)
