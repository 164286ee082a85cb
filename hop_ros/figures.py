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
