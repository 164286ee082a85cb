"""Check every node's parameters before a run starts, by building each node once, unseen.

The nodes' own declarations (names, types, ranges, choices, cross-checks such as a release height
below L0) are the only definition of what they accept; building them here, in a context whose
DDS discovery is off and whose only transport is UDP, applies exactly those checks without a node
becoming visible to anybody or touching shared memory. Side effects are avoided: the analysis
node is built without its bag.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from hop_ros.interfaces import ACTIVATION_PATTERN, ACTUATOR, ANALYSIS, SIMULATOR, VISUALIZER
from hop_ros.suite.config import UsageError

# Parameters whose value would do something when a node is built (open a file).
SIDE_EFFECTS = {ANALYSIS: {'output': ''}}
# The environment of the nodes built here: no discovery, and UDP only (Fast DDS's variable).
UNSEEN = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


def node_classes() -> dict[str, type]:
    from hop_ros.nodes.activation_pattern import ActivationPatternNode
    from hop_ros.nodes.actuator import ActuatorNode
    from hop_ros.nodes.analysis import AnalysisNode
    from hop_ros.nodes.simulator import SimulatorNode
    return {SIMULATOR: SimulatorNode, ACTUATOR: ActuatorNode,
            ACTIVATION_PATTERN: ActivationPatternNode, ANALYSIS: AnalysisNode}


def viewer_classes() -> dict[str, type]:
    """The viewers that can be built unseen (not the bridge: it would open its server; the suite
    checks its port instead)."""
    from hop_ros.nodes.visualizer import VisualizerNode
    return {VISUALIZER: VisualizerNode}


def check_nodes(node_params: Mapping[str, Mapping[str, Any]], namespace: str = '') -> None:
    """Build each node with its parameters; UsageError naming the node and the value if one
    refuses, or if a parameter is not one the node declares."""
    import rclpy

    # Read when the context's participant is made, at its first node. Without shared memory:
    # every discovery-off participant of every domain shares one port there (7000), and a
    # runner building its nodes here sat in Fast DDS for 90 s (a Jazzy CI run).
    saved = {name: os.environ.get(name) for name in UNSEEN}
    os.environ.update(UNSEEN)
    try:
        context = rclpy.Context()
        rclpy.init(context=context)
        _build_all(context, node_params, namespace)
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _build_all(context, node_params: Mapping[str, Mapping[str, Any]], namespace: str) -> None:
    import rclpy
    import rclpy.logging
    from rclpy.parameter import Parameter

    from hop_ros.nodes.common import check_parameter_overrides, one_line, user_errors

    # Their ready lines would read as if the run had started.
    classes = {**node_classes(), **{name: cls for name, cls in viewer_classes().items()
                                    if name in node_params}}
    for name in classes:
        rclpy.logging.set_logger_level(_logger_name(name, namespace),
                                       rclpy.logging.LoggingSeverity.ERROR)
    try:
        for name, cls in classes.items():
            values = {**node_params.get(name, {}), **SIDE_EFFECTS.get(name, {})}
            try:
                overrides = [Parameter(k, value=v) for k, v in values.items()]
            except (TypeError, ValueError) as exc:
                raise UsageError(f'-p {name}...: {one_line(exc)}') from None
            node = None
            try:
                node = cls(context=context, namespace=namespace or None,
                           parameter_overrides=overrides, start_parameter_services=False,
                           enable_rosout=False)
                check_parameter_overrides(node)
            except user_errors() as exc:
                raise UsageError(f'{name}: {one_line(exc)}') from None
            finally:
                if node is not None:
                    node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def _logger_name(node: str, namespace: str) -> str:
    return '.'.join([p for p in namespace.split('/') if p] + [node])
