"""S with its uncertainty: the GA run with many seeds per model, and what the spread allows.

Each seed is one GA run (``optimize_pattern(seed=s, repetitions=1)``, the same pipeline as the
committed patterns: full-activation candidate, unconstrained genes held), analysed like Table 2.
The committed patterns are the best of seeds 0, 1, 2, so they are among these runs.

The ordering test asks whether Hill Fv is more stable than linear Fv (smaller |S|) in each Fl
row: a one-sided Mann-Whitney rank test on |S| of the two sets of seeds, and whether the two
ranges overlap at all. The GA histories give what an early-stopped GA would have returned
(best individual's f after n generations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hop_ros.files import json_safe
from hop_ros.model.analysis import analyze_pattern
from hop_ros.model.ga import optimize_pattern_runs
from hop_ros.model.muscle import LAWS, MODELS, SIX, model_key
from hop_ros.model.params import Params
from hop_ros.model.progress import bar as progress_bar

CHECKPOINTS = (5, 10, 20, 50, 100)      # generations at which the GA's best is read


@dataclass
class SeedStudy:
    seeds: list[int]
    S: dict[str, list[float]] = field(default_factory=dict)
    yfix: dict[str, list[float]] = field(default_factory=dict)
    P: dict[str, list[float]] = field(default_factory=dict)
    f: dict[str, list[float]] = field(default_factory=dict)
    stable: dict[str, list[bool]] = field(default_factory=dict)
    # f [Hz] of each run's best individual after CHECKPOINTS generations (GA runs only)
    f_at: dict[str, dict[int, list[float]]] = field(default_factory=dict)
    # the patterns themselves (not written to JSON), and Table 3 per seed: the mean of that
    # seed's six Fv-linear/Hill patterns on all nine models (see table3_per_seed)
    patterns: dict[str, list] = field(default_factory=dict, repr=False)
    table3: dict[str, dict[str, list]] = field(default_factory=dict)

    def to_json(self) -> dict:
        """The ``seed_study`` block: {"M[fl,fv]": {"S": [...], "yfix": [...], "P": [...]}}."""
        return json_safe({k: {'S': self.S[k], 'yfix': self.yfix[k], 'P': self.P[k]}
                          for k in self.S})

    def detail(self) -> dict:
        return json_safe({'seeds': self.seeds, 'f': self.f, 'stable': self.stable,
                          'table3': self.table3,
                          'f_after_generations': {k: {str(g): v for g, v in d.items()}
                                                  for k, d in self.f_at.items()},
                          'ordering': ordering(self), 'ranges': ranges(self),
                          'ga_convergence': ga_convergence(self)})


def run_seed_study(seeds: int | list[int], params: Params | None = None,
                   models=MODELS, progress: bool | None = None) -> SeedStudy:
    """GA + analysis for every seed (0 ... seeds-1, or the given list) and model."""
    seed_list = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    study = SeedStudy(seeds=seed_list)
    bar = progress_bar(len(seed_list) * len(models), 'seed study', progress)
    for fl, fv in models:
        k = model_key(fl, fv)
        for name in ('S', 'yfix', 'P', 'f', 'stable'):
            getattr(study, name)[k] = []
        study.f_at[k] = {g: [] for g in CHECKPOINTS}
        for s in seed_list:
            pat, runs = optimize_pattern_runs(fl, fv, seed=s, repetitions=1, params=params,
                                              progress=False)
            study.patterns.setdefault(k, []).append(pat)
            a = analyze_pattern(fl, fv, pat.genes, pat.release_height, params,
                                grid_step=pat.grid_step)
            study.S[k].append(a.S)
            study.yfix[k].append(a.yfix)
            study.P[k].append(a.P)
            study.f[k].append(a.f)
            study.stable[k].append(bool(a.stable))
            T = runs[0].history_T
            for g in CHECKPOINTS:
                study.f_at[k][g].append(float(1.0 / T[min(g, T.size) - 1]))
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f'{k} seed {s}')
    if bar is not None:
        bar.close()
    if all(model_key(fl, fv) in study.patterns for fl, fv in SIX):
        study.table3 = table3_per_seed(study, params)
    return study


def table3_per_seed(study: SeedStudy, params: Params | None = None) -> dict:
    """Table 3 for each seed: the mean of that seed's six patterns on the nine models; per model
    the lists S, yfix and stable (the readings' criterion: |S| < 1 inside 1.01 ... 1.20 m,
    reached by the map)."""
    from hop_ros.model.ga import mean_pattern
    from hop_ros.readings import verdict

    out = {model_key(fl, fv): {'S': [], 'yfix': [], 'stable': []} for fl, fv in MODELS}
    for i in range(len(study.seeds)):
        mean = mean_pattern([study.patterns[model_key(fl, fv)][i] for fl, fv in SIX])
        for fl, fv in MODELS:
            a = analyze_pattern(fl, fv, mean.genes, mean.release_height, params,
                                grid_step=mean.grid_step)
            v = verdict(a)
            cell = out[model_key(fl, fv)]
            cell['S'].append(v['S'])
            cell['yfix'].append(v['yfix'])
            cell['stable'].append(v['stable'])
    return out


def ranges(study: SeedStudy) -> dict:
    out = {}
    for k, S in study.S.items():
        s = np.array([x for x in S if x is not None and math.isfinite(x)])
        out[k] = {'S_min': float(s.min()) if s.size else None,
                  'S_max': float(s.max()) if s.size else None,
                  'S_median': float(np.median(s)) if s.size else None,
                  'yfix_min': float(np.nanmin(study.yfix[k])),
                  'yfix_max': float(np.nanmax(study.yfix[k])),
                  'P_min': float(np.nanmin(study.P[k])), 'P_max': float(np.nanmax(study.P[k])),
                  'f_min': float(np.nanmin(study.f[k])), 'f_max': float(np.nanmax(study.f[k])),
                  'stable': f'{sum(study.stable[k])}/{len(study.stable[k])}'}
    return out


def ordering(study: SeedStudy) -> dict:
    """Per Fl row: is |S| of Hill Fv smaller than of linear Fv? Mann-Whitney U (one-sided), the
    probability that a random Hill seed beats a random linear one, and the two ranges."""
    from scipy.stats import mannwhitneyu

    out = {}
    for fl in LAWS:
        kh, kl = model_key(fl, 'hill'), model_key(fl, 'linear')
        if kh not in study.S or kl not in study.S:
            continue
        h = np.abs(np.array(study.S[kh], dtype=float))
        lin = np.abs(np.array(study.S[kl], dtype=float))
        h, lin = h[np.isfinite(h)], lin[np.isfinite(lin)]
        # Exact p without ties (seeds that found the same pattern tie), else the normal
        # approximation with the tie correction.
        both = np.concatenate([h, lin])
        method = 'exact' if np.unique(both).size == both.size else 'asymptotic'
        test = mannwhitneyu(h, lin, alternative='less', method=method)
        out[fl] = {'hill': kh, 'linear': kl, 'n_hill': int(h.size), 'n_linear': int(lin.size),
                   'U': float(test.statistic), 'p_value': float(test.pvalue), 'method': method,
                   'P_hill_smaller': float(np.mean(h[:, None] < lin[None, :])),
                   'abs_S_hill_max': float(h.max()), 'abs_S_linear_min': float(lin.min()),
                   'ranges_overlap': bool(h.max() >= lin.min()),
                   'hill_more_stable': bool(test.pvalue < 0.01)}
    return out


def ga_convergence(study: SeedStudy) -> dict:
    """f [Hz] of the best individual after n generations: range over the seeds, per model with
    Fv linear or Hill (the Fv-constant optimum is full activation, which no generation count
    changes)."""
    out = {}
    for fl, fv in SIX:
        k = model_key(fl, fv)
        if k not in study.f_at:
            continue
        out[k] = {str(g): [float(np.min(v)), float(np.max(v))]
                  for g, v in study.f_at[k].items()}
    return out


def format_seed_study(study: SeedStudy, committed_S: dict[str, float] | None = None) -> str:
    rng = ranges(study)
    n = len(study.seeds)
    lines = [f'Seed study: {n} GA seeds per model ({study.seeds[0]} ... {study.seeds[-1]})',
             f'{"model":<22}{"committed S":>12}{"S range":>20}{"median":>9}{"yfix range":>20}'
             f'{"P range":>20}{"stable":>8}']
    for k, r in rng.items():
        c = committed_S.get(k) if committed_S else None
        committed = '-' if c is None else f'{c:+.3f}'
        lines.append(f'{k:<22}{committed:>12}{_range(r["S_min"], r["S_max"], "+.3f"):>20}'
                     f'{r["S_median"]:>+9.3f}{_range(r["yfix_min"], r["yfix_max"], ".4f"):>20}'
                     f'{_range(r["P_min"], r["P_max"], ".4f"):>20}{r["stable"]:>8}')
    if study.table3:
        lines.append('Table 3 per seed (mean of that seed\'s six patterns): S range, stable in '
                     '1.01-1.20 m')
        for k, v in study.table3.items():
            S = [x for x in v['S'] if x is not None]
            rng_S = _range(min(S), max(S), '+.3f') if S else '-'
            lines.append(f'  {k:<22}{rng_S:>20}{sum(v["stable"]):>6}/{len(v["stable"])}')
    lines.append('Ordering, |S| of Hill Fv < linear Fv (one-sided Mann-Whitney U on |S|):')
    for fl, o in ordering(study).items():
        lines.append(f'  Fl {fl:<9} U = {o["U"]:.0f}, p = {o["p_value"]:.2g}, '
                     f'P(|S_hill| < |S_linear|) = {o["P_hill_smaller"]:.3f}; max |S_hill| '
                     f'{o["abs_S_hill_max"]:.3f} vs min |S_linear| {o["abs_S_linear_min"]:.3f}'
                     f' ({"ranges overlap" if o["ranges_overlap"] else "ranges disjoint"})')
    lines.append('GA stopped early: f [Hz] of the best individual after n generations '
                 '(range over the seeds)')
    conv = ga_convergence(study)
    gens = [str(g) for g in CHECKPOINTS]
    lines.append(f'  {"model":<20}' + ''.join(f'{"n=" + g:>14}' for g in gens))
    for k, d in conv.items():
        lines.append(f'  {k:<20}' + ''.join(f'{_range(*d[g], ".2f"):>14}' for g in gens))
    return '\n'.join(lines)


def _range(lo, hi, spec: str) -> str:
    if lo is None or hi is None:
        return '-'
    return f'{format(lo, spec)} ... {format(hi, spec)}'
