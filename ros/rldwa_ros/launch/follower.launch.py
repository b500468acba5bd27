"""Launch the rldwa follower: ``ros2 launch rldwa_ros follower.launch.py [params_file:=...]``.

Arguments: ``params_file`` (default: the package's config/follower.yaml), ``use_sim_time``
(``true`` under Gazebo), ``namespace``; topics are relative (scan, odom, person, cmd_vel), so a
namespace or remappings place them.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("rldwa_ros"), "config",
                                  "follower.yaml")
    params = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ros__parameters YAML of the follower"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              description="use /clock (simulation)"),
        DeclareLaunchArgument("namespace", default_value="", description="node namespace"),
        Node(
            package="rldwa_ros",
            executable="follower",
            name="rldwa_follower",
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            parameters=[params, {"use_sim_time": LaunchConfiguration("use_sim_time")}],
            remappings=[("scan", "scan"), ("odom", "odom"), ("person", "person"),
                        ("cmd_vel", "cmd_vel")],
        ),
    ])
