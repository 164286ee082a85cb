"""Figures 2-5 of the paper from our own results (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hop_ros.model.activation import activation_at
from hop_ros.model.analysis import return_map
from hop_ros.model.batch import trajectory
from hop_ros.model.muscle import LAWS, MuscleLaw
from hop_ros.model.params import Params


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def figure2(path: Path, params: Params | None = None) -> Path:
    """The force-length and force-velocity laws."""
    plt = _plt()
    params = params or Params()
    fig, (ax_l, ax_v) = plt.subplots(1, 2, figsize=(9, 3.5))
    L = np.linspace(0.75, 1.0, 300)
    v = np.linspace(-2.5, 1.5, 400)
    for law in LAWS:
        m = MuscleLaw(law, law, params)
        ax_l.plot(params.L0 - L, m.fl_factor(L), label=law)
        ax_v.plot(v, m.fv_factor(v), label=law)
    ax_l.set(xlabel='leg compression L0 - L [m]', ylabel='Fl', title='force-length', ylim=(0, 2.6))
    ax_v.set(xlabel='v [m/s]', ylabel='Fv', title='force-velocity', ylim=(0, 1.7))
    for ax in (ax_l, ax_v):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure3(path: Path, rep, params: Params | None = None) -> Path:
    """Each model's optimal pattern, the height and the muscle force over one periodic cycle."""
    plt = _plt()
    params = params or Params()
    fig, axes = plt.subplots(3, 3, figsize=(11, 8), sharex=True)
    for i, fl in enumerate(LAWS):
        for j, fv in enumerate(LAWS):
            ax = axes[i, j]
            k = f'{fl},{fv}'
            pat, res = rep.patterns[k], rep.table2[k]
            y0 = res.yfix if np.isfinite(res.yfix) else pat.release_height
            status, tr = trajectory(fl, fv, pat.genes, y0, params, grid_step=pat.grid_step)
            t = np.linspace(0, 0.6, 600)
            A = [activation_at(pat.genes, pat.grid_step, x) for x in t]
            ax.plot(t, A, 'k--', lw=1, label='A(t)')
            if status == 0:
                ax.axvspan(tr['t_td'], tr['t_to'], color='0.9')
                ax.plot(tr['t'], tr['F'] / params.Fmax, 'C3', label='Fm / Fmax')
                ax.plot(t, _height(t, y0, tr, params) - params.L0 + 0.8, 'C0',
                        label='y - 0.2 m')
            ax.set_title(f'M[{fl},{fv}]', fontsize=9)
            ax.set_ylim(0, 2.2)
            if i == 2:
                ax.set_xlabel('t [s]')
    axes[0, 0].legend(fontsize=7, loc='upper left')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _height(t, y0, tr, params):
    """y(t) over a cycle: ballistic flight around the recorded stance."""
    g, L0 = params.g, params.L0
    y = np.empty_like(t)
    down = t < tr['t_td']
    y[down] = y0 - 0.5 * g * t[down] ** 2
    stance = (t >= tr['t_td']) & (t <= tr['t_to'])
    y[stance] = np.interp(t[stance], tr['t'], tr['y'])
    up = t > tr['t_to']
    dt = t[up] - tr['t_to']
    y[up] = L0 + tr['v_to'] * dt - 0.5 * g * dt ** 2
    return y


def _return_maps(path: Path, rows: dict, pattern_of, title: str, params) -> Path:
    plt = _plt()
    fig, axes = plt.subplots(3, 3, figsize=(10, 9), sharex=True, sharey=True)
    y0 = np.linspace(1.0, 1.2, 161)
    for i, fl in enumerate(LAWS):
        for j, fv in enumerate(LAWS):
            ax = axes[i, j]
            k = f'{fl},{fv}'
            pat = pattern_of(k)
            y1 = return_map(fl, fv, pat.genes, y0, params, grid_step=pat.grid_step)
            ax.plot(y0, y0, 'k--', lw=0.8)
            ax.plot(y0, y1, 'C0', lw=2)
            for fp in rows[k].fixed_points:
                ax.plot(fp.y, fp.y, 'o', color='C2' if fp.stable else 'C3', ms=5)
            ax.set_title(f'M[{fl},{fv}]  S = {rows[k].S:.2f}', fontsize=9)
            ax.set_xlim(1.0, 1.2)
            ax.set_ylim(1.0, 1.25)
            ax.grid(alpha=0.3)
            if i == 2:
                ax.set_xlabel('y0 [m]')
            if j == 0:
                ax.set_ylabel('y1 [m]')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def all_figures(rep, out_dir: Path, params: Params | None = None) -> list[Path]:
    params = params or Params()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        figure2(out_dir / 'figure2_muscle_laws.png', params),
        figure3(out_dir / 'figure3_optimal_patterns.png', rep, params),
        _return_maps(out_dir / 'figure4_return_maps_optimal.png', rep.table2,
                     lambda k: rep.patterns[k], 'Return maps, optimal activation', params),
        _return_maps(out_dir / 'figure5_return_maps_mean.png', rep.table3,
                     lambda k: rep.mean, 'Return maps, mean activation', params),
    ]


# --- the studies of issue 12: seeds, sweeps, readings, triggers ---------------------------------

def figure_seed_study(path: Path, study, committed_S: dict, paper_S: dict) -> Path:
    """S of every GA seed per model (dots), the committed pattern's S (bar), the paper's (x)."""
    plt = _plt()
    keys = list(study.S)
    fig, ax = plt.subplots(figsize=(9, 4.2))
    rng = np.random.default_rng(0)
    for i, k in enumerate(keys):
        s = np.array([np.nan if v is None else v for v in study.S[k]], dtype=float)
        ax.plot(i + rng.uniform(-0.15, 0.15, s.size), s, 'o', ms=3.5, color='C0', alpha=0.7,
                label='GA seeds' if i == 0 else None)
        if committed_S.get(k) is not None:
            ax.plot([i - 0.3, i + 0.3], [committed_S[k]] * 2, '-', color='C3', lw=2,
                    label='committed pattern' if i == 0 else None)
        if paper_S.get(k) is not None:
            ax.plot(i, paper_S[k], 'x', color='k', ms=8, mew=2,
                    label='paper' if i == 0 else None)
    ax.axhline(1, color='0.6', lw=0.8, ls='--')
    ax.axhline(-1, color='0.6', lw=0.8, ls='--')
    ax.set_xticks(range(len(keys)), [k.replace('M[', '').replace(']', '') for k in keys],
                  rotation=30, ha='right', fontsize=8)
    ax.set_ylabel('S = dy1/dy0 at the fixed point')
    ax.set_title(f'S across {len(study.seeds)} GA seeds per model (optimal patterns)', pad=24)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='lower center', bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


_SWEEP_LABEL = {'mu': 'µ [s/m] (linear Fv slope)', 'vmax': 'vmax [m/s] (Hill Fv)'}


def figure_sweeps(path: Path, fixed: list, reoptimized: list | None = None,
                  paper_value: float | None = None, quantity: str = 'S') -> Path:
    """One quantity against the swept parameter, one line per model (pattern fixed), dots for
    the GA re-run per value."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for i, r in enumerate(fixed):
        ax.plot(r.values, r.column(quantity), '-', color=f'C{i}',
                label=f'M[{r.fl},{r.fv}], pattern fixed')
    for i, r in enumerate(reoptimized or []):
        ax.plot(r.values, r.column(quantity), 'o', color=f'C{i}', ms=5, mfc='none',
                label=f'M[{r.fl},{r.fv}], GA per value')
    param = fixed[0].param
    if paper_value is not None:
        ax.axvline(paper_value, color='0.5', ls=':', lw=1, label='Table 1')
    if quantity == 'S':
        ax.axhline(-1, color='0.6', lw=0.8, ls='--')
        ax.axhline(1, color='0.6', lw=0.8, ls='--')
    ax.set_xlabel(_SWEEP_LABEL.get(param, param))
    ax.set_ylabel(quantity)
    ax.set_title(f'{quantity} against {_SWEEP_LABEL.get(param, param).split(" ")[0]}')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_sweep_panels(path: Path, result, quantities=('S', 'yfix', 'CEL', 'f')) -> Path:
    """`hop-ros sweep --plot`: every quantity of one sweep against the parameter."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(quantities), figsize=(3.2 * len(quantities), 3.2))
    for ax, q in zip(np.atleast_1d(axes), quantities):
        ax.plot(result.values, result.column(q), 'o-' if result.reoptimize else '-', ms=3)
        ax.set_xlabel(_SWEEP_LABEL.get(result.param, result.param), fontsize=8)
        ax.set_title(q, fontsize=9)
        ax.grid(alpha=0.3)
    fig.suptitle(f'M[{result.fl},{result.fv}]: sweep of {result.param} '
                 f'({"GA per value" if result.reoptimize else "pattern fixed"})', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figure_readings(path: Path, readings: dict, params: Params | None = None) -> Path:
    """Return maps of the Fv-constant models with the mean pattern of each Table 3 reading."""
    plt = _plt()
    params = params or Params()
    names = list(readings)
    fig, axes = plt.subplots(3, len(names), figsize=(3.1 * len(names), 8.2), sharex=True,
                             sharey=True)
    y0 = np.linspace(1.0, 1.3, 241)
    for j, name in enumerate(names):
        mean = readings[name].mean
        for i, fl in enumerate(LAWS):
            ax = axes[i, j]
            y1 = return_map(fl, 'constant', mean.genes, y0, params, grid_step=mean.grid_step)
            ax.plot(y0, y0, 'k--', lw=0.8)
            ax.axvspan(1.01, 1.20, color='0.93')
            ax.plot(y0, y1, 'C0', lw=1.8)
            cell = readings[name].cells()[f'M[{fl},constant]']
            if cell['yfix'] is not None:
                ax.plot(cell['yfix'], cell['yfix'], 'o', ms=5,
                        color='C2' if cell['stable'] else 'C3')
            ax.set_title(f'{name}: M[{fl},constant]', fontsize=8)
            ax.set_xlim(1.0, 1.3)
            ax.set_ylim(1.0, 1.6)
            ax.grid(alpha=0.3)
            if i == 2:
                ax.set_xlabel('y0 [m]')
            if j == 0:
                ax.set_ylabel('y1 [m]')
    fig.suptitle('Fv-constant models, mean pattern under each reading (grey: 1.01-1.20 m; '
                 'green: stable fixed point in range, red: not)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def figure_clock_multipliers(path: Path, triggers: dict) -> Path:
    """Floquet multipliers of the clock trigger in the complex plane, both pattern sets."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    phi = np.linspace(0, 2 * np.pi, 300)
    markers = {'constant': 's', 'linear': 'o', 'hill': '^'}
    for ax, part in zip(axes, ('optimal', 'mean')):
        ax.plot(np.cos(phi), np.sin(phi), 'k-', lw=0.8)
        for k, row in triggers[part].items():
            fl, fv = k[2:-1].split(',')
            for m in row['clock'].get('multipliers', []):
                ax.plot(m[0], m[1], markers[fv], color=f'C{LAWS.index(fl)}', ms=6, mfc='none',
                        label=k)
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles))
        ax.legend(uniq.values(), uniq.keys(), fontsize=6, loc='lower left', ncol=1)
        ax.set_title(f'clock trigger, {part} pattern{"s" if part == "optimal" else ""}',
                     fontsize=9)
        ax.set_xlabel('Re')
        ax.set_ylabel('Im')
        ax.set_aspect('equal')
        ax.set_xlim(-4, 1.6)
        ax.set_ylim(-1.6, 1.6)
        ax.grid(alpha=0.3)
    fig.suptitle('Floquet multipliers of the (apex height, phase) map: stable inside the unit '
                 'circle (marker = Fv, colour = Fl)', fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
