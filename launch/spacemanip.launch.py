"""Launch the simulator, trajectory and controller nodes of a scenario (full ROS 2 installs).

``ros2 launch spacemanip_ros spacemanip.launch.py params:=<file> namespace:=<ns>
publish_clock:=<true|false>`` (defaults: the trapezoid scenario's parameters, no namespace, the
simulator publishes /clock). Two robots in one domain: launch twice, ``namespace:=robot1`` and
``namespace:=robot2 publish_clock:=false``. Without ``ros2 launch``, use ``run_scenario``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    """Return the three nodes, each with the same parameters file, in one namespace."""
    default = os.path.join(get_package_share_directory("spacemanip_ros"), "config", "params",
                           "trapezoid.yaml")
    params = LaunchConfiguration("params")
    namespace = LaunchConfiguration("namespace")
    clock = {"publish_clock": LaunchConfiguration("publish_clock")}
    return LaunchDescription([
        DeclareLaunchArgument("params", default_value=default,
                              description="ros__parameters file for the three nodes"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the robot (frame prefix follows it)"),
        DeclareLaunchArgument("publish_clock", default_value="true",
                              description="the simulator publishes /clock (one per domain)"),
        *(Node(package="spacemanip_ros", executable=name, name=name, namespace=namespace,
               output="screen", parameters=[params, *([clock] if name == "simulator" else [])])
          for name in ("controller", "trajectory", "simulator")),
    ])
