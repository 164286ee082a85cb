"""``hop-ros suite``: the hopping loop's nodes started by script (what launch would do).

:mod:`.cli` parses and prints; :mod:`.config` validates everything before a process starts
(:mod:`.preflight` builds each node once, unseen); :mod:`.processes` starts each node in its own
process group and stops it by signalling the group; :mod:`.observer` is the runner's ROS node;
:mod:`.run` is one run; :mod:`.summary` its result; :mod:`.composed` the one-process variant.
"""

from hop_ros.suite.cli import main, register, run_from_args

__all__ = ['main', 'register', 'run_from_args']
