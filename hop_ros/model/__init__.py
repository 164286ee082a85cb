"""The physics of the paper: plain numpy/scipy/numba, no ROS import anywhere under this package."""

from hop_ros.model.errors import ModelInputError
from hop_ros.model.muscle import LAWS, MuscleLaw, muscle_force
from hop_ros.model.params import Params, load_params

__all__ = ['LAWS', 'ModelInputError', 'MuscleLaw', 'Params', 'load_params', 'muscle_force']
