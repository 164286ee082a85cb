"""Sensitivity sweeps: S, yfix, CEL and f of one model as one Table 1 parameter varies.

Either the committed pattern is held fixed (how the stability of *that* hop depends on the
parameter) or the GA is re-run for every value (how the optimum's stability does). The values
are spread over worker threads (the compiled kernels release the GIL), with a progress bar on a
terminal.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from hop_ros.files import json_safe
from hop_ros.model.activation import Pattern, load_pattern
from hop_ros.model.analysis import analyze_pattern
from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import Params
from hop_ros.model.progress import bar as progress_bar
from hop_ros.paths import pattern_path

# The Table 1 values a sweep may vary (Params field names); 'µ' is accepted for mu.
SWEEP_PARAMS = ('L0', 'm', 'g', 'Fmax', 'Lopt', 'w', 'c', 'vmax', 'K', 'N', 'k', 'mu')
ALIASES = {'µ': 'mu', 'μ': 'mu'}
QUANTITIES = ('S', 'yfix', 'CEL', 'f')


def param_name(name: str) -> str:
    name = ALIASES.get(name, name)
    if name not in SWEEP_PARAMS:
        raise ModelInputError(f'--param {name!r}: expected one of {", ".join(SWEEP_PARAMS)}')
    return name


@dataclass
class SweepResult:
    fl: str
    fv: str
    param: str
    reoptimize: bool
    rows: list[dict] = field(default_factory=list)   # one per value, in the order given
    pattern: str = ''

    @property
    def values(self) -> list[float]:
        return [r['value'] for r in self.rows]

    def column(self, q: str) -> list[float]:
        return [math.nan if r[q] is None else r[q] for r in self.rows]

    def to_dict(self) -> dict:
        return json_safe({'model': f'M[{self.fl},{self.fv}]', 'fl': self.fl, 'fv': self.fv,
                          'param': self.param, 'reoptimize': self.reoptimize,
                          'pattern': self.pattern, 'rows': self.rows})


def _point(task: tuple) -> dict:
    """One value of a sweep (runs in a worker): analysis of the fixed or re-optimised pattern."""
    fl, fv, param, value, base, pattern, reoptimize, seed, repetitions = task
    params = base.replace(**{param: value})
    if reoptimize:
        from hop_ros.model.ga import optimize_pattern
        pattern = optimize_pattern(fl, fv, seed=seed, repetitions=repetitions, params=params,
                                   progress=False)
    a = analyze_pattern(fl, fv, pattern.genes, pattern.release_height, params,
                        grid_step=pattern.grid_step)
    row = {'value': value, 'yfix': a.yfix, 'S': a.S, 'CEL': a.CEL, 'f': a.f, 'P': a.P,
           'stable': bool(a.stable), 'converges_all': bool(a.converges_from['all']),
           'fixed_points': [p.to_dict() for p in a.fixed_points]}
    if reoptimize:
        row['release_height'] = pattern.release_height
    return json_safe(row)


def sweep(fl: str, fv: str, param: str, values, *, reoptimize: bool = False,
          pattern: Pattern | None = None, params: Params | None = None, jobs: int | None = None,
          progress: bool | None = None, seed: int = 0, repetitions: int = 3) -> SweepResult:
    """S, yfix, CEL, f, P for each value of ``param``.

    pattern: the pattern held fixed (default: the committed one of M[fl, fv]); with
    ``reoptimize`` the GA (seeds seed ... seed+repetitions-1, best kept) runs for every value.
    jobs: worker threads (default: the machine's CPUs; 1 = no pool). Every value is
    validated (as a Params) before anything runs, so a bad value is one error line.
    """
    param = param_name(param)
    base = params or Params()
    values = [float(v) for v in values]
    if not values:
        raise ModelInputError('--values: expected at least one number')
    for v in values:
        base.replace(**{param: v})          # raises ModelInputError naming the bad value
    if pattern is None:
        pattern = load_pattern(pattern_path(fl, fv))
    tasks = [(fl, fv, param, v, base, pattern, reoptimize, seed, repetitions) for v in values]
    jobs = min(len(tasks), jobs or os.cpu_count() or 1)
    rows: list[dict | None] = [None] * len(tasks)
    bar = progress_bar(len(tasks), f'sweep M[{fl},{fv}] {param}', progress)
    if jobs <= 1:
        for i, t in enumerate(tasks):
            rows[i] = _point(t)
            if bar is not None:
                bar.update(1)
    else:
        # Threads: the kernels release the GIL, and numba's OpenMP layer is thread-safe (it is
        # not fork-safe, and spawned processes would each load every kernel again).
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(_point, t): i for i, t in enumerate(tasks)}
            for fut in as_completed(futures):
                rows[futures[fut]] = fut.result()
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    source = 'GA per value' if reoptimize else str(pattern.provenance.get('source', '')) or \
        f'committed pattern of M[{pattern.fl},{pattern.fv}]'
    return SweepResult(fl, fv, param, reoptimize, rows, source)


def format_sweep(result: SweepResult) -> str:
    lines = [f'Sweep of {result.param} for M[{result.fl},{result.fv}] '
             f'({"GA re-run per value" if result.reoptimize else "pattern fixed"})',
             f'{result.param:>10}{"yfix":>10}{"S":>9}{"CEL":>8}{"f":>8}{"P":>9}  stable']
    for r in result.rows:
        def fmt(x, spec):
            return '-' if x is None else format(x, spec)
        lines.append(f'{r["value"]:>10g}{fmt(r["yfix"], ".4f"):>10}{fmt(r["S"], "+.3f"):>9}'
                     f'{fmt(r["CEL"], ".3f"):>8}{fmt(r["f"], ".3f"):>8}{fmt(r["P"], ".4f"):>9}'
                     f'  {"yes" if r["stable"] else "no"}')
    return '\n'.join(lines)


def write_json(result: SweepResult, path: str | Path) -> Path:
    from hop_ros.files import write_json as _write
    return _write(path, result.to_dict())
