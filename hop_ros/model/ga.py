"""The genetic algorithm of Appendix A, seeded and reproducible.

Population 200, 100 generations. Each generation keeps its fittest 100; the next one is those 100
copied (50 %), 50 scattered (gene-wise uniform) pairwise recombinations of them (25 %) and 50
mutants of them with one gene in five re-drawn (25 %). Every individual carries a release height:
descendants start where their (first) parent's cycle ended (y1 passed on as y0), which favours
periodic solutions. The initial population is random with y0 = 1.05 m.

Genes outside every stance: fitness never sees genes whose interpolation support lies wholly in
flight, yet they decide how a perturbed cycle (earlier or later touch-down) is driven. After the
run, :func:`hold_unconstrained` sets them to the nearest gene the stance did use (held before
touch-down and after take-off). The fitness of the evaluated cycle is unchanged by construction;
for the Fv-constant models this turns the optimal full activation in stance into A = 1 everywhere,
the pattern the paper shows in its Figure 3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hop_ros.model.activation import GRID_STEP, LEVELS, N_GENES, Pattern
from hop_ros.model.analysis import IDENTITY_TOL, performance
from hop_ros.model.batch import simulate_cycles
from hop_ros.model.errors import ModelInputError
from hop_ros.model.muscle import model_codes
from hop_ros.model.params import Params
from hop_ros.model.progress import bar as progress_bar

Y0_INITIAL = 1.05
# Descendants' release heights are kept where the model is defined and the map is searched.
Y0_BOUNDS = (1.0005, 1.5)
UNCONSTRAINED_CHOICES = ('hold', 'keep')


@dataclass(frozen=True)
class GAConfig:
    population: int = 200
    generations: int = 100
    elite: int = 100            # kept and copied each generation
    recombined: int = 50        # scattered pairwise recombinations
    mutation_rate: float = 0.2  # one gene in five
    n_genes: int = N_GENES
    grid_step: float = GRID_STEP
    y0_initial: float = Y0_INITIAL

    def __post_init__(self) -> None:
        if self.population < 4 or self.generations < 1:
            raise ModelInputError(f'population={self.population}, generations='
                                  f'{self.generations}: expected population >= 4 and '
                                  f'generations >= 1')
        if not (1 <= self.elite and self.elite + self.recombined <= self.population):
            raise ModelInputError(f'elite={self.elite}, recombined={self.recombined}: expected '
                                  f'1 <= elite and elite + recombined <= population '
                                  f'({self.population})')

    @classmethod
    def with_population(cls, population: int, generations: int = 100) -> 'GAConfig':
        """Appendix A's proportions (50 % kept, 25 % recombined, 25 % mutated) at any size."""
        return cls(population=population, generations=generations, elite=population // 2,
                   recombined=population // 4)

    @property
    def mutated(self) -> int:
        return self.population - self.elite - self.recombined


@dataclass
class GAResult:
    genes: np.ndarray
    y0: float
    y1: float
    T: float
    fitness: float
    history: np.ndarray = field(repr=False)   # best fitness per generation
    seed: int | None = None
    config: GAConfig = field(default_factory=GAConfig)
    # The best individual's cycle time and apex per generation: what a run stopped after that
    # generation would have returned (the random stream of a shorter run is the same).
    history_T: np.ndarray = field(default=None, repr=False)
    history_y1: np.ndarray = field(default=None, repr=False)


def _fitness(res, params: Params) -> np.ndarray:
    P = performance(res.y1, res.T, params)
    return np.where(res.ok & np.isfinite(P), P, -np.inf)


def optimize(fl: str, fv: str, seed: int | None = 0, params: Params | None = None,
             config: GAConfig | None = None, progress: bool | None = None) -> GAResult:
    """One GA run for model M[fl, fv]. Same seed and inputs give the same result."""
    model_codes(fl, fv)
    params = params or Params()
    cfg = config or GAConfig()
    rng = np.random.default_rng(seed)
    levels = np.asarray(LEVELS)
    n, m = cfg.population, cfg.n_genes
    genes = levels[rng.integers(0, levels.size, size=(n, m))]
    y0 = np.full(n, cfg.y0_initial)
    history = np.empty(cfg.generations)
    history_T = np.empty(cfg.generations)
    history_y1 = np.empty(cfg.generations)
    bar = progress_bar(cfg.generations, f'M[{fl},{fv}] seed {seed}', progress)
    for gen in range(cfg.generations):
        res = simulate_cycles(fl, fv, genes, y0, params, grid_step=cfg.grid_step)
        fit = _fitness(res, params)
        order = np.argsort(-fit, kind='stable')
        history[gen] = fit[order[0]]
        history_T[gen] = res.T[order[0]]
        history_y1[gen] = res.y1[order[0]]
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f'P={history[gen]:.4f}')
        if gen == cfg.generations - 1:
            break
        elite = order[:cfg.elite]
        # Descendants start where the parent's cycle ended; a failed parent passes its own y0.
        passed = np.where(res.ok, res.y1, y0)
        passed = np.clip(passed, *Y0_BOUNDS)
        parents_a = rng.choice(elite, size=cfg.recombined)
        parents_b = rng.choice(elite, size=cfg.recombined)
        mask = rng.random((cfg.recombined, m)) < 0.5
        recombined = np.where(mask, genes[parents_a], genes[parents_b])
        parents_m = rng.choice(elite, size=cfg.mutated)
        mutants = genes[parents_m].copy()
        hit = rng.random(mutants.shape) < cfg.mutation_rate
        # A mutated gene takes one of the *other* four levels, so every hit is a change.
        current = np.searchsorted(levels, mutants)
        shift = rng.integers(1, levels.size, size=mutants.shape)
        mutants = np.where(hit, levels[(current + shift) % levels.size], mutants)
        genes = np.concatenate([genes[elite], recombined, mutants])
        y0 = np.concatenate([passed[elite], passed[parents_a], passed[parents_m]])
    if bar is not None:
        bar.close()
    best = int(order[0])
    return GAResult(genes=genes[best].copy(), y0=float(y0[best]), y1=float(res.y1[best]),
                    T=float(res.T[best]), fitness=float(fit[best]), history=history, seed=seed,
                    config=cfg, history_T=history_T, history_y1=history_y1)


def hold_unconstrained(fl: str, fv: str, genes, y0: float, params: Params | None = None,
                       grid_step: float = GRID_STEP) -> np.ndarray:
    """Genes whose support [t_{i-1}, t_{i+1}] misses the stance of the cycle from y0 are set to
    the nearest gene the stance used (held before touch-down and after take-off)."""
    genes = np.asarray(genes, dtype=float).copy()
    res = simulate_cycles(fl, fv, genes, y0, params, grid_step=grid_step)
    if not res.ok[0]:
        return genes
    t_td, t_to = float(res.t_td[0]), float(res.t_to[0])
    idx = np.arange(genes.size)
    used = ((idx + 1) * grid_step > t_td) & ((idx - 1) * grid_step < t_to)
    # The last gene is held beyond the grid, so it is used by any stance that outlasts the grid.
    if t_to > (genes.size - 1) * grid_step:
        used[-1] = True
    if not used.any():
        return genes
    first, last = int(np.argmax(used)), int(genes.size - 1 - np.argmax(used[::-1]))
    genes[:first] = genes[first]
    genes[last + 1:] = genes[last]
    return genes


def full_activation_candidate(fl: str, fv: str, params: Params | None = None,
                              config: GAConfig | None = None) -> GAResult | None:
    """A = 1 throughout, released from its best periodic height, scored like a GA individual.

    The paper reports full activation as the optimum of the Fv-constant models. The GA rarely
    lands exactly on it: with a conservative stance every height is periodic, so passing y1 on as
    y0 never lifts an A = 1 individual to the height where T = 0.5 s, and the GA settles for a
    near-full pattern that pumps energy with a short activation ramp at touch-down. Scoring this
    one extra candidate with the same fitness lets the better of the two win. It only competes
    when its return map is the identity (a conservative model); None otherwise.
    """
    from scipy.optimize import brentq

    params = params or Params()
    cfg = config or GAConfig()
    genes = np.ones(cfg.n_genes)
    probe = np.linspace(1.01, 1.3, 30)
    res = simulate_cycles(fl, fv, genes, probe, params, grid_step=cfg.grid_step)
    if not np.all(res.ok) or np.max(np.abs(res.y1 - probe)) >= IDENTITY_TOL:
        return None

    def cycle_time_excess(y: float) -> float:
        return float(simulate_cycles(fl, fv, genes, y, params, grid_step=cfg.grid_step).T[0]) - 0.5

    lo, hi = probe[0], probe[-1]
    if cycle_time_excess(lo) > 0 or cycle_time_excess(hi) < 0:
        return None
    # P = y1 * w(T) rises with y while T <= 0.5 s and falls steeply after: best where T = 0.5 s.
    y = brentq(cycle_time_excess, lo, hi, xtol=1e-13)
    r = simulate_cycles(fl, fv, genes, y, params, grid_step=cfg.grid_step)
    fit = float(_fitness(r, params)[0])
    return GAResult(genes=genes, y0=float(y), y1=float(r.y1[0]), T=float(r.T[0]), fitness=fit,
                    history=np.array([fit]), seed=None, config=cfg,
                    history_T=np.array([float(r.T[0])]), history_y1=np.array([float(r.y1[0])]))


def optimize_pattern(fl: str, fv: str, seed: int = 0, repetitions: int = 1,
                     params: Params | None = None, config: GAConfig | None = None,
                     progress: bool | None = None, full_activation: bool = True,
                     unconstrained: str = 'hold') -> Pattern:
    """The best of ``repetitions`` GA runs (seeds seed, seed+1, ...) as a Pattern with provenance.

    With ``full_activation`` the A = 1 candidate (see :func:`full_activation_candidate`) competes
    too, on the same fitness; the provenance says which one won. ``unconstrained``: 'hold' sets
    the genes no stance used to the nearest used one (:func:`hold_unconstrained`); 'keep' leaves
    the GA's random values in them.
    """
    return optimize_pattern_runs(fl, fv, seed, repetitions, params, config, progress,
                                 full_activation, unconstrained)[0]


def optimize_pattern_runs(fl: str, fv: str, seed: int = 0, repetitions: int = 1,
                          params: Params | None = None, config: GAConfig | None = None,
                          progress: bool | None = None, full_activation: bool = True,
                          unconstrained: str = 'hold') -> tuple[Pattern, list[GAResult]]:
    """:func:`optimize_pattern` and the GA runs behind it (their per-generation histories)."""
    if unconstrained not in UNCONSTRAINED_CHOICES:
        raise ModelInputError(f'unconstrained={unconstrained!r}: expected one of '
                              f'{", ".join(UNCONSTRAINED_CHOICES)}')
    cfg = config or GAConfig()
    runs = [optimize(fl, fv, seed + r, params, cfg, progress) for r in range(repetitions)]
    best = max(runs, key=lambda r: r.fitness)
    provenance = {
        'method': 'genetic algorithm (Haeufle et al. 2010, appendix A)',
        'seed': int(best.seed), 'seeds_tried': [int(r.seed) for r in runs],
        'fitness_of_each_run': [round(float(r.fitness), 6) for r in runs],
        'population': cfg.population, 'generations': cfg.generations,
    }
    full = full_activation_candidate(fl, fv, params, cfg) if full_activation else None
    if full is not None:
        provenance['full_activation_fitness'] = round(full.fitness, 9)
        if full.fitness > best.fitness:
            best = full
            provenance['seed'] = None      # no GA run produced the winner
            provenance['method'] = ('full activation A = 1 at T = 0.5 s: fitter than every GA '
                                    'run (see fitness_of_each_run)')
    genes = (hold_unconstrained(fl, fv, best.genes, best.y0, params, cfg.grid_step)
             if unconstrained == 'hold' else best.genes)
    provenance.update({
        'fitness': round(float(best.fitness), 9), 'y0': round(best.y0, 9),
        'y1': round(best.y1, 9), 'T': round(best.T, 9),
        'unconstrained_genes': ('held at the nearest gene used in stance'
                                if unconstrained == 'hold' else 'kept as the GA left them'),
    })
    return Pattern(fl=fl, fv=fv, activation=tuple(float(g) for g in genes),
                   grid_step=cfg.grid_step, release_height=float(np.clip(best.y0, 1.0, 1.5)),
                   provenance=provenance), runs


def mean_pattern(patterns: list[Pattern], fl: str = 'constant', fv: str = 'constant') -> Pattern:
    """The gene-wise mean of patterns (section 3.3), labelled for model M[fl, fv]."""
    if not patterns:
        raise ValueError('mean_pattern needs at least one pattern')
    steps = {p.grid_step for p in patterns}
    lengths = {len(p.activation) for p in patterns}
    if len(steps) != 1 or len(lengths) != 1:
        raise ValueError('mean_pattern: patterns must share grid_step and length')
    genes = np.mean([p.genes for p in patterns], axis=0)
    release = float(np.mean([p.release_height for p in patterns]))
    return Pattern(fl=fl, fv=fv, activation=tuple(float(g) for g in genes),
                   grid_step=steps.pop(), release_height=release,
                   provenance={'method': 'mean of patterns (section 3.3)',
                               'of': [f'{p.fl},{p.fv}' for p in patterns]})
