"""The shape of a checked explanation (hop_ros.explanations, hop_ros.mechanisms): one dict per
claim, and the names of the models it is checked on."""

from __future__ import annotations

from hop_ros.files import json_safe
from hop_ros.model.muscle import LAWS

MODELS = [(fl, fv) for fl in LAWS for fv in LAWS]
SIX = [(fl, fv) for fl, fv in MODELS if fv != 'constant']


def model_key(fl: str, fv: str) -> str:
    """The key of model M[fl,fv] in a reproduction's tables."""
    return f'{fl},{fv}'


def check(id_, claim, holds, finding, numbers, command='hop-ros reproduce') -> dict:
    """One checked claim: what is said, whether it holds, the measured finding and numbers."""
    return json_safe({'id': id_, 'claim': claim, 'holds': holds, 'finding': finding,
                      'numbers': numbers, 'command': command})
