"""hop_ros: a vertically hopping point mass on an inverse Hill-type muscle, and its ROS 2 nodes.

The physics lives in :mod:`hop_ros.model` (numpy/scipy/numba, no ROS import); the nodes under
:mod:`hop_ros.nodes` are thin adapters around it.
"""

__version__ = '0.1.0'
