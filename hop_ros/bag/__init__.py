"""rosbag2-compatible MCAP bags: one writer (:mod:`.writer`), a tolerant reader (:mod:`.reader`),
``metadata.yaml`` (:mod:`.metadata`), crash recovery (:mod:`.recover`) and ``bag info``
(:mod:`.info`). No rclpy import at package level: the reader and the tools work without ROS.
"""

from hop_ros.bag.errors import BagError

__all__ = ['BagError']
