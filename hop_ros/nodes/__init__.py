"""The ROS 2 nodes: thin adapters around hop_ros.model (simulator, actuator, activation_pattern,
analysis, ...). Importing this package loads no rclpy; each module does."""
