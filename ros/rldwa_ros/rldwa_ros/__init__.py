"""ROS 2 package wrapper of :mod:`rldwa.ros2.node` (the follower node)."""
