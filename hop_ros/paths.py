"""Where the package's data (config/, patterns, msg_docs/) lives, installed or in a checkout."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = 'hop_ros'


def share_dir() -> Path:
    """The directory that holds ``config/`` and ``msg_docs/``.

    Order: ``$HOP_ROS_SHARE``; the source checkout this module was imported from (so an editable
    install and the test suite use the working tree); ``<prefix>/share/hop_ros`` of this Python;
    the ament index (a colcon workspace).
    """
    env = os.environ.get('HOP_ROS_SHARE')
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[1]
    if (checkout / 'package.xml').is_file() and (checkout / 'config').is_dir():
        return checkout
    prefixed = Path(sys.prefix) / 'share' / PACKAGE
    if (prefixed / 'config').is_dir():
        return prefixed
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE))
    except Exception:  # noqa: BLE001 - any failure means "not in an ament prefix"
        return checkout


def config_dir() -> Path:
    return share_dir() / 'config'


def patterns_dir() -> Path:
    return config_dir() / 'patterns'


def pattern_path(fl: str, fv: str) -> Path:
    """The committed GA-optimal pattern of model M[fl, fv]."""
    return patterns_dir() / f'{fl}_{fv}.yaml'
