"""Launch the simulator, trajectory and controller nodes of a scenario (full ROS 2 installs).

``ros2 launch spacemanip_ros spacemanip.launch.py params:=<file>`` (default: the trapezoid
scenario's parameters). Without ``ros2 launch``, use ``run_scenario`` instead.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    """Return the three nodes, each with the same parameters file."""
    default = os.path.join(get_package_share_directory("spacemanip_ros"), "config", "params",
                           "trapezoid.yaml")
    params = LaunchConfiguration("params")
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default,
                              description="ros__parameters file for the three nodes"),
        *(Node(package="spacemanip_ros", executable=name, name=name, output="screen",
               parameters=[params]) for name in ("controller", "trajectory", "simulator")),
    ])
