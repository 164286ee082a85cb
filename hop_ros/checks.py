"""The shape of a checked explanation (hop_ros.explanations, hop_ros.mechanisms): one dict per
claim."""

from __future__ import annotations

from hop_ros.files import json_safe


def check(id_, claim, holds, finding, numbers, command='hop-ros reproduce') -> dict:
    """One checked claim: what is said, whether it holds, the measured finding and numbers."""
    return json_safe({'id': id_, 'claim': claim, 'holds': holds, 'finding': finding,
                      'numbers': numbers, 'command': command})
