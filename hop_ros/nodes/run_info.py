"""``hopper/run_info``: what a late joiner needs to know of a run, and one run per namespace.

The simulator publishes one durable std_msgs/String holding a JSON object (msg_docs/
hopper_run_info.md): the run's id and start time, its mode, control period, release height,
perturbation schedule and model parameters. A second simulator in the same domain and namespace
would answer the same actuators and mix two runs' events, so the younger of two (later start
time; the id breaks a tie) refuses to run.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from typing import Any

from std_msgs.msg import String


def new_run(node_name: str, **fields: Any) -> dict[str, Any]:
    # The process group tells a runner which simulator is its own child.
    return {'run_id': uuid.uuid4().hex, 'started_unix_ns': time.time_ns(), 'node': node_name,
            'pid': os.getpid(), 'pgid': os.getpgrp(), **fields}


def to_msg(info: dict[str, Any]) -> String:
    return String(data=json.dumps(info, sort_keys=True))


def parse(msg: String) -> dict[str, Any] | None:
    """The run description in ``msg``, or None if it is not one."""
    try:
        info = json.loads(msg.data)
    except (TypeError, ValueError):
        return None
    if not isinstance(info, dict) or not isinstance(info.get('run_id'), str) \
            or not isinstance(info.get('started_unix_ns'), int):
        return None
    return info


def is_older(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether run ``a`` started before run ``b`` (and so keeps the namespace)."""
    return (a['started_unix_ns'], a['run_id']) < (b['started_unix_ns'], b['run_id'])


def conflict_line(domain: str, namespace: str, other: dict[str, Any]) -> str:
    ago = (time.time_ns() - other['started_unix_ns']) / 1e9
    return (f'another simulator runs in domain {domain}, namespace {namespace} '
            f'({other.get("node", "?")}, pid {other.get("pid", "?")}, started {ago:.1f} s ago): '
            f'one run per domain and namespace; choose another domain (ROS_DOMAIN_ID, or '
            f'hop-ros suite --domain-id N) or namespace (--ros-args -r __ns:=/run2, or '
            f'hop-ros suite --namespace /run2)')
