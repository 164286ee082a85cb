"""The event kinds of a hop, as the integrators report them and the pattern triggers consume them.

Plain integer codes so that compiled kernels can compare them; ``EVENT_NAMES`` gives the words the
ROS event topic uses (``hop_ros.interfaces``).
"""

TOUCHDOWN, TAKEOFF, APEX, RELEASE = 1, 2, 3, 4
EVENT_NAMES = {TOUCHDOWN: 'touchdown', TAKEOFF: 'takeoff', APEX: 'apex', RELEASE: 'release'}
EVENT_CODES = {name: code for code, name in EVENT_NAMES.items()}
