"""The ROS 2 host of the follower stack (DESIGN.md sections 1 and 5).

- :mod:`rldwa.ros2.convert`: ROS messages <-> :mod:`rldwa.types` (duck-typed: rclpy messages and
  ``rosbags`` dataclasses alike);
- :mod:`rldwa.ros2.node`: ``FollowerCore`` (the per-tick logic, ROS-free) and ``FollowerNode``
  (rclpy, imported only when used; ``rldwa ros2``);
- :mod:`rldwa.ros2.replay`: a rosbag2 (sqlite3 or mcap) through the follower with ``rosbags``
  (``rldwa replay BAG``).

Importing this package needs neither rclpy nor rosbags.
"""
