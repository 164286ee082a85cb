"""``--composed``: the four nodes of the loop in one process, on one executor.

Started by the runner as ``python -m hop_ros.suite --composed-container SPEC``; SPEC is a JSON
file with each node's parameters, the executor kind and the namespace. The process outlives the
simulator's end of run (the analysis node must take the last events) until the runner stops it.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

from hop_ros.interfaces import ACTIVATION_PATTERN, ACTUATOR, ANALYSIS, SIMULATOR

# Built listeners first; run_nodes destroys in reverse, so the simulator stops stepping first
# and the analysis node, which closes its bag, goes last.
BUILD_ORDER = (ANALYSIS, ACTUATOR, ACTIVATION_PATTERN, SIMULATOR)


def container_main(spec_path: str) -> int:
    from rclpy.parameter import Parameter

    from hop_ros.nodes.common import run_nodes
    from hop_ros.suite.preflight import node_classes

    spec = json.loads(Path(spec_path).read_text(encoding='utf-8'))
    classes = node_classes()
    factories = [functools.partial(classes[name], namespace=spec.get('namespace') or None,
                                   parameter_overrides=[Parameter(k, value=v)
                                                        for k, v in params.items()])
                 for name in BUILD_ORDER for params in (spec['params'][name],)]
    executor = 'single' if spec.get('executor') == 'single' else 'events'
    return run_nodes(factories, ['composed', '--executor', executor], name='composed',
                     end_when_done=False)
