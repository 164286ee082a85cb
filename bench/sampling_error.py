"""How much holding the muscle force over a control period moves the apex (no ROS).

Run: .venv/bin/python bench/sampling_error.py

For M[hill,hill] with its committed pattern, from its fixed point, one cycle: y1 of the
sampled-control model (what the lockstep loop reproduces exactly) minus y1 of the continuous
model, for control periods 1 ms ... 0.1 ms; and the same for a loop with one period of actuation
latency (the force applied over period k computed from the state at k-1), the usual shape of a
controller that answers one tick late.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hop_ros.model.activation import activation_at, load_pattern  # noqa: E402
from hop_ros.model.analysis import fixed_points  # noqa: E402
from hop_ros.model.batch import simulate_cycles  # noqa: E402
from hop_ros.model.hopper import APEX, hold_step  # noqa: E402
from hop_ros.model.muscle import model_codes, muscle_force  # noqa: E402
from hop_ros.model.params import Params  # noqa: E402
from hop_ros.paths import pattern_path  # noqa: E402


def delayed_cycle(fl: str, fv: str, genes, grid: float, y0: float, Ts: float,
                  params: Params) -> float:
    """One sampled cycle whose force lags the state by one period."""
    p = params.as_array()
    flc, fvc = model_codes(fl, fv)
    ev = np.empty((4, 4))
    y, v, pending = y0, 0.0, 0.0
    for k in range(int(2.0 / Ts)):
        F = muscle_force(flc, fvc, activation_at(genes, grid, k * Ts), y, v, p)
        y, v, n = hold_step(y, v, pending, Ts, p, ev)
        pending = F
        for i in range(n):
            if ev[i, 0] == APEX:
                return float(ev[i, 2])
    return float('nan')


def main() -> None:
    fl, fv = 'hill', 'hill'
    params = Params()
    pat = load_pattern(pattern_path(fl, fv))
    points, _ = fixed_points(fl, fv, pat.genes, params, release_height=pat.release_height)
    y0 = min(points, key=lambda fp: abs(fp.y - pat.release_height)).y
    y_cont = simulate_cycles(fl, fv, pat.genes, y0, params).y1[0]
    print(f'M[{fl},{fv}] from its fixed point {y0:.5f} m; continuous y1 = {y_cont:.6f} m')
    print(f'{"period":>10} {"held force":>14} {"held + 1 period late":>22}   (y1 - continuous y1)')
    for Ts in (1e-3, 5e-4, 2.5e-4, 1e-4):
        held = simulate_cycles(fl, fv, pat.genes, y0, params, control_period=Ts).y1[0]
        late = delayed_cycle(fl, fv, pat.genes, pat.grid_step, y0, Ts, params)
        print(f'{Ts * 1e3:8.2f} ms {1e3 * (held - y_cont):+11.3f} mm {1e3 * (late - y_cont):+19.3f} mm')


if __name__ == '__main__':
    main()
