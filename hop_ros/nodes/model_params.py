"""The physics parameters of a node, declared the same way in every node that needs them.

One source: the ``params_file`` parameter (default: the package's ``config/params.yaml``), whose
values become the defaults of one ROS parameter per model value (``L0``, ``m``, ``Fmax``, ...).
So ``-p L0:=1.1`` or a ``--params-file`` entry overrides a single value in any node, and the
simulator, the actuator and the activation pattern node cannot read different physics unless a
user sets them differently on purpose.
"""

from __future__ import annotations

from typing import Any

from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import FL_HILL_WIDTHS, Params, load_params
from hop_ros.nodes.common import (StartupError, declare_bool, declare_float, declare_string)

# name -> (range, description). Wide physical bounds; Params checks the finer constraints
# (signs, Lopt < L0) and names the value it refuses.
NUMBERS = {
    'L0': ((0.1, 10.0), 'Leg rest length [m]; the leg touches the ground below it.'),
    'm': ((0.01, 1e5), 'Body mass [kg].'),
    'g': ((0.01, 100.0), 'Gravitational acceleration [m/s^2].'),
    'Fmax': ((1.0, 1e6), 'Maximum isometric muscle force [N].'),
    'Lopt': ((0.01, 10.0), 'Optimal muscle length [m] (Hill Fl), < L0.'),
    'w': ((0.001, 10.0), 'Width of the Hill force-length relation.'),
    'c': ((-1000.0, -1e-6), 'Curvature of the Hill force-length relation (< 0).'),
    'vmax': ((-100.0, -1e-6), 'Maximum contraction velocity [m/s] (< 0, pushing element).'),
    'K': ((1e-6, 100.0), 'Curvature constant of the Hill force-velocity relation.'),
    'N': ((1e-6, 100.0), 'Eccentric force enhancement of the Hill force-velocity relation.'),
    'k': ((1e-6, 1000.0), 'Slope of the linear force-length relation [1/m].'),
    'mu': ((1e-6, 100.0), 'Slope of the linear force-velocity relation [s/m].'),
}
NAMES = (*NUMBERS, 'fl_hill_width', 'ground_clamp')


def declare_model_params(node, read_only: bool) -> Params:
    """Declare ``params_file`` and one parameter per model value; returns the Params they give.

    ``read_only``: whether the values may change at runtime (the actuator's law may; the
    simulator's mechanics may not change under a running hopper).
    """
    path = declare_string(node, 'params_file', '',
                          "Model parameter YAML; '' = the package's config/params.yaml. Its "
                          'values are the defaults of the per-value parameters below.',
                          read_only=True)
    try:
        base = load_params(path or None)
    except ModelInputError as exc:
        raise StartupError(str(exc)) from None
    for name, ((lo, hi), text) in NUMBERS.items():
        declare_float(node, name, getattr(base, name), lo, hi, text, read_only=read_only)
    declare_string(node, 'fl_hill_width', base.fl_hill_width,
                   'Reading of the Hill force-length width (docs/model.md): touchdown_0.8 '
                   '(Fl(L0) = 0.8), literal (Lopt*w), w_absolute (w).', choices=FL_HILL_WIDTHS,
                   read_only=read_only)
    declare_bool(node, 'ground_clamp', base.ground_clamp,
                 'The leg cannot pull the ground: ground force = max(muscle force, 0).',
                 read_only=read_only)
    try:
        return model_params(node, {}, base)
    except ModelInputError as exc:
        raise StartupError(str(exc)) from None


def model_params(node, changes: dict[str, Any], base: Params | None = None) -> Params:
    """The node's Params with ``changes`` (name -> value) applied; ModelInputError if invalid."""
    values = {name: changes[name] if name in changes else node.get_parameter(name).value
              for name in NAMES}
    if values['fl_hill_width'] not in FL_HILL_WIDTHS:
        raise ModelInputError(f'fl_hill_width={values["fl_hill_width"]!r}: expected one of '
                              f'{", ".join(FL_HILL_WIDTHS)}')
    return (base or Params()).replace(**values)
