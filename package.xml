<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spacemanip_ros</name>
  <version>0.1.0</version>
  <description>
    Full-pose SE(3) workspace control of free-floating space manipulators with non-zero
    momentum: free-floating multibody simulator, SE(3) trajectory generator, momentum-reduced
    feedback-linearizing PID controller with singularity-robust inverse, and MCAP recording.
  </description>
  <maintainer email="maintainers@spacemanip-ros.invalid">spacemanip_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every package imported at run time (nodes, bag tools, launch file). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- The compiled fast path (core/fast_numba.py, core/control_numba.py); without it the
       nodes run the numpy backend (several times slower). -->
  <exec_depend>python3-numba</exec_depend>
  <!-- rosdep's pip key; it installs the mcap library too. -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
