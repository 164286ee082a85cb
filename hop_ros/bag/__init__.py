"""rosbag2-compatible MCAP bags: one writer (:mod:`.writer`) and the rules every recording node
shares (:mod:`.recording`), a reader that trusts the files over ``metadata.yaml``
(:mod:`.reader`), damage-tolerant scanning (:mod:`.scan`), rosbag2 metadata and QoS
(:mod:`.metadata`), crash recovery (:mod:`.recover`) and ``bag info`` (:mod:`.info`). No rclpy
import at package level: the reader and the tools work without ROS.
"""

from hop_ros.bag.errors import BagError

__all__ = ['BagError']
