"""Table 3 under four readings of the paper: what its mean pattern is made of.

Table 3 applies the mean of the six Fv-linear/Hill optimal patterns to all nine models. What the
mean contains outside the six nominal stances is not in the paper, and it decides the Fv-constant
rows. Each reading is a named way to build the six patterns:

* ``hold`` -- the committed patterns: genes that no stance of the evaluated cycle used are held at
  the nearest used gene (the project's default, ``ga.hold_unconstrained``).
* ``keep`` -- the GA's values left in those genes (``optimize_pattern(unconstrained='keep')``).
* ``max_to_contact_end`` -- the paper's own description of its patterns (section 3.1: activation
  "remains at this maximum level until the end of the contact"): the committed patterns with every
  gene from the nominal take-off on set to the maximum level.
* ``fitness_hop`` -- the GA run with the text's fitness, P = (y1 - L0) w(T) (eq. 5 as printed),
  instead of the P = y1 w(T) that every published P obeys (``Params.fitness_height='hop'``).

``keep`` and ``fitness_hop`` need GA runs; their patterns are committed under
``config/patterns/readings/<reading>/`` (``hop-ros reproduce --optimize --save-patterns DIR``
writes them again, from the same seeds, and a test checks they are what the GA gives).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hop_ros.files import json_safe
from hop_ros.model.activation import LEVELS, Pattern, load_pattern, save_pattern
from hop_ros.model.analysis import (FIXED_POINT_RANGE, RETURN_MAP_RANGE, IDENTITY_TOL,
                                    PatternAnalysis, analyze_pattern, return_map)
from hop_ros.model.batch import simulate_cycles
from hop_ros.model.errors import ModelInputError
from hop_ros.model.ga import mean_pattern, optimize_pattern
from hop_ros.model.muscle import LAWS, MODELS, SIX, model_key
from hop_ros.model.params import Params
from hop_ros.paths import patterns_dir

READINGS = ('hold', 'keep', 'max_to_contact_end', 'fitness_hop')
READING_TEXT = {
    'hold': 'genes outside the stance held at the nearest used gene (the committed patterns)',
    'keep': "genes outside the stance kept as the GA left them",
    'max_to_contact_end': 'activation at its maximum from the nominal take-off on (paper, 3.1)',
    'fitness_hop': 'GA fitness on the hop height y1 - L0 (eq. 5 as printed)',
}
# Readings whose six patterns come from their own GA runs (committed under readings/<name>/).
GA_READINGS = ('keep', 'fitness_hop')


def reading_dir(reading: str, root: Path | None = None) -> Path:
    return Path(root or patterns_dir()) / 'readings' / reading


def check_reading(reading: str) -> str:
    if reading not in READINGS:
        raise ModelInputError(f'reading={reading!r}: expected one of {", ".join(READINGS)}')
    return reading


def reading_params(reading: str, params: Params | None = None) -> Params:
    """The model parameters a reading analyses with (fitness_hop scores P on y1 - L0)."""
    params = params or Params()
    return params.replace(fitness_height='hop') if reading == 'fitness_hop' else params


def max_to_contact_end(pattern: Pattern, params: Params | None = None) -> Pattern:
    """``pattern`` with every gene at or after its nominal take-off set to the maximum level.

    The nominal take-off is that of the cycle from the pattern's release height (the cycle the GA
    evaluated). Genes before it are unchanged.
    """
    res = simulate_cycles(pattern.fl, pattern.fv, pattern.genes, pattern.release_height, params,
                          grid_step=pattern.grid_step)
    if not res.ok[0]:
        raise ModelInputError(f'M[{pattern.fl},{pattern.fv}]: the cycle from the release height '
                              f'fails ({res.status_names()[0]}); no nominal take-off')
    t_to = float(res.t_to[0])
    genes = pattern.genes.copy()
    times = np.arange(genes.size) * pattern.grid_step
    genes[times >= t_to] = LEVELS[-1]
    return Pattern(fl=pattern.fl, fv=pattern.fv, activation=tuple(float(g) for g in genes),
                   grid_step=pattern.grid_step, release_height=pattern.release_height,
                   provenance={'method': 'max_to_contact_end of the committed pattern',
                               'nominal_takeoff': round(t_to, 9),
                               'first_gene_set': int(np.argmax(times >= t_to))})


def six_patterns(reading: str, hold: dict[str, Pattern], *, optimize: bool = False,
                 seed: int = 0, repetitions: int = 3, params: Params | None = None,
                 progress: bool | None = None, save_dir: Path | None = None
                 ) -> dict[str, Pattern]:
    """The six Fv-linear/Hill patterns of a reading, keyed 'fl,fv'.

    ``hold`` are the hold reading's nine patterns (committed or just optimised). With
    ``optimize`` the GA readings are re-run (seeds seed ... seed+repetitions-1, best kept) and,
    with ``save_dir``, written to ``save_dir/readings/<reading>/``.
    """
    check_reading(reading)
    out = {}
    for fl, fv in SIX:
        k = f'{fl},{fv}'
        if reading == 'hold':
            pat = hold[k]
        elif reading == 'max_to_contact_end':
            pat = max_to_contact_end(hold[k], params)
        elif optimize:
            kw = {'unconstrained': 'keep'} if reading == 'keep' else {}
            pat = optimize_pattern(fl, fv, seed=seed, repetitions=repetitions,
                                   params=reading_params(reading, params), progress=progress,
                                   **kw)
            pat = dataclasses.replace(pat, provenance={
                'reading': reading,
                'fitness_height': reading_params(reading, params).fitness_height,
                **pat.provenance})
            if save_dir is not None:
                save_pattern(pat, reading_dir(reading, save_dir) / f'{fl}_{fv}.yaml')
        else:
            pat = load_pattern(reading_dir(reading) / f'{fl}_{fv}.yaml')
        out[k] = pat
    return out


def neutral_band(fl: str, fv: str, genes, params: Params | None = None, *,
                 grid_step: float, lo: float = FIXED_POINT_RANGE[0],
                 hi: float = FIXED_POINT_RANGE[1], resolution: float = 1e-3) -> float | None:
    """The lowest height from which the map is the identity (|y1 - y0| < IDENTITY_TOL) all the
    way up to ``hi``, or None: where a conservative stance leaves every height where it is."""
    ys = np.arange(lo + resolution / 2, hi, resolution)
    g = np.abs(return_map(fl, fv, genes, ys, params, grid_step=grid_step) - ys)
    flat = np.isfinite(g) & (g < IDENTITY_TOL)
    if not flat[-1]:
        return None
    i = len(flat) - 1
    while i > 0 and flat[i - 1]:
        i -= 1
    return float(ys[i])


def verdict(a: PatternAnalysis) -> dict:
    """{'yfix', 'S', 'stable'} of one Table 3 cell.

    stable: a fixed point with |S| < 1 inside the paper's 1.01 ... 1.20 m that the iterated map
    reaches from at least one of those release heights. yfix and S are that fixed point's (the
    one reached from most heights), else the primary fixed point's; None where there is none
    (S = 1 and yfix None for a map that is the identity).
    """
    lo, hi = RETURN_MAP_RANGE
    conv = a.converges_from
    best, best_count = None, 0
    for fp in a.fixed_points:
        if not (lo <= fp.y <= hi and abs(fp.S) < 1.0):
            continue
        count = sum(1 for y, c in zip(conv['limits'], conv['converged'])
                    if c and y is not None and abs(y - fp.y) < 1e-6)
        if count > best_count:
            best, best_count = fp, count
    if best is not None:
        return {'yfix': float(best.y), 'S': float(best.S), 'stable': True}
    if a.identity:
        return {'yfix': None, 'S': 1.0, 'stable': False}
    finite = math.isfinite(a.yfix)
    return {'yfix': float(a.yfix) if finite else None,
            'S': float(a.S) if finite else None, 'stable': False}


@dataclass
class ReadingResult:
    reading: str
    six: dict[str, Pattern]
    mean: Pattern
    table3: dict[str, PatternAnalysis]           # keyed 'fl,fv'
    bands: dict[str, float | None]

    def cells(self) -> dict[str, dict]:
        return {model_key(*k.split(',')): verdict(a) for k, a in self.table3.items()}

    def detail(self) -> dict:
        out = {}
        for k, a in self.table3.items():
            conv = a.converges_from
            out[model_key(*k.split(','))] = json_safe({
                'fixed_points': [p.to_dict() for p in a.fixed_points],
                'primary': {'yfix': a.yfix, 'S': a.S, 'f': a.f, 'P': a.P, 'CEL': a.CEL},
                'converged_from': f'{sum(conv["converged"])}/{len(conv["converged"])}',
                'limits': conv['limits'], 'neutral_band_from': self.bands[k]})
        return out


def analyze_reading(reading: str, six: dict[str, Pattern], params: Params | None = None
                    ) -> ReadingResult:
    """The reading's mean pattern on all nine models."""
    p = reading_params(reading, params)
    mean = mean_pattern([six[f'{fl},{fv}'] for fl, fv in SIX])
    table3, bands = {}, {}
    for fl, fv in MODELS:
        k = f'{fl},{fv}'
        table3[k] = analyze_pattern(fl, fv, mean.genes, mean.release_height, p,
                                    grid_step=mean.grid_step)
        bands[k] = (neutral_band(fl, fv, mean.genes, p, grid_step=mean.grid_step)
                    if fv == 'constant' else None)
    return ReadingResult(reading, six, mean, table3, bands)


def findings(results: dict[str, ReadingResult], table2_f: dict[str, dict[str, float]]) -> dict:
    """Which of the paper's Table 3 findings each reading gives.

    table2_f: per reading, f [Hz] of the Fv-constant optimum under that reading's fitness (the
    paper's Table 2 says 2 Hz) -- see reproduce.fv_constant_optimum_f.
    """
    out = {}
    for name, res in results.items():
        cells = res.cells()
        fv_const = [cells[model_key(fl, 'constant')]['stable'] for fl in LAWS]
        others = [cells[model_key(fl, fv)]['stable'] for fl, fv in SIX]
        hill_better = []
        for fl in LAWS:
            h, lin = cells[model_key(fl, 'hill')], cells[model_key(fl, 'linear')]
            hill_better.append(h['S'] is not None and lin['S'] is not None
                               and abs(h['S']) < abs(lin['S']))
        fs = table2_f.get(name, {})
        out[name] = {
            'fv_constant_rows_unstable': not any(fv_const),
            'fv_linear_hill_rows_stable': all(others),
            'hill_fv_more_stable_in_every_fl_row': all(hill_better),
            'table2_fv_constant_optimum_at_2hz': bool(fs) and all(
                abs(f - 2.0) < 5e-3 for f in fs.values()),
            'table2_fv_constant_optimum_f': fs,
        }
    return out


def format_readings(results: dict[str, ReadingResult], found: dict) -> str:
    lines = ['Table 3 under four readings of the mean pattern (yfix m / S / stable: |S| < 1 '
             'inside 1.01-1.20 m, reached by the map)']
    names = list(results)
    lines.append(f'{"model":<22}' + ''.join(f'{n:>26}' for n in names))
    for fl, fv in MODELS:
        key = model_key(fl, fv)
        row = f'{key:<22}'
        for n in names:
            c = results[n].cells()[key]
            y = '-' if c['yfix'] is None else f'{c["yfix"]:.4f}'
            S = '-' if c['S'] is None else f'{c["S"]:+.2f}'
            row += f'{y + " / " + S + " / " + ("yes" if c["stable"] else "no"):>26}'
        lines.append(row)
    lines.append('Published findings each reading gives:')
    for label, k in (('Fv-constant rows unstable', 'fv_constant_rows_unstable'),
                     ('Fv-linear/Hill rows stable', 'fv_linear_hill_rows_stable'),
                     ('Hill Fv more stable in every Fl row', 'hill_fv_more_stable_in_every_fl_row'),
                     ("Table 2's Fv-constant f = 2 Hz", 'table2_fv_constant_optimum_at_2hz')):
        lines.append(f'  {label:<38}' + ''.join(
            f'{("yes" if found[n][k] else "no"):>26}' for n in names))
    return '\n'.join(lines)
