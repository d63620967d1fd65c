#!/usr/bin/env bash
# Build the ROS 2 interface packages the PyPI wheels lack (tf2_msgs: TFMessage, for /tf and
# /tf_static) with colcon and the wheels' rosidl toolchain, into .venv/ros_interfaces.
# Skipped when tf2_msgs is already importable (a ROS install, or an earlier build).
# The message definition is upstream's (ros2/geometry2, tf2_msgs/msg/TFMessage.msg) and the
# package name is upstream's, so the type name and RIHS01 hash match real tf2 consumers.
# Usage: scripts/build_interfaces.sh   (after scripts/setup_venv.sh; needs cmake, a C/C++
# compiler; ~20 s on 2 cores). scripts/ros_env.sh puts the result on the paths.
set -eo pipefail
cd "$(dirname "$0")/.."
VENV=$(cd .venv && pwd -P)
PREFIX="$VENV/ros_interfaces"
source scripts/ros_env.sh
if "$VENV/bin/python" -c "import tf2_msgs.msg" 2>/dev/null; then
  exit 0
fi
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"

# The wheels' exported CMake targets name the include directories of the machine that built
# them; point them at this venv's Python and numpy headers.
py_inc=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
np_inc=$("$VENV/bin/python" -c "import numpy; print(numpy.get_include())")
grep -rlE "/opt/python/cp311-cp311/include/python3.11|/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/(_core|core)/include" \
    "$VENV"/share/*/cmake 2>/dev/null | while read -r f; do
  sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$py_inc#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_inc#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/core/include#$np_inc#g" \
         "$f"
done

work="$VENV/ros_interfaces_build"
pkg="$work/src/tf2_msgs"
mkdir -p "$pkg/msg"
echo "geometry_msgs/TransformStamped[] transforms" > "$pkg/msg/TFMessage.msg"
cat > "$pkg/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs (TFMessage only), built from the PyPI rosidl wheels</description>
  <maintainer email="none@example.com">spacemanip_ros</maintainer>
  <license>BSD</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
EOF
cat > "$pkg/CMakeLists.txt" <<'EOF'
cmake_minimum_required(VERSION 3.5)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs)
ament_package()
EOF
(cd "$work" && "$VENV/bin/colcon" --log-base "$work/log" build --merge-install \
    --build-base "$work/build" --install-base "$PREFIX" \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" >/dev/null) || {
  echo "build_interfaces.sh: colcon build of tf2_msgs failed (log: $work/log)" >&2; exit 1; }
source scripts/ros_env.sh
"$VENV/bin/python" -c "import tf2_msgs.msg" \
  && echo "tf2_msgs built into $PREFIX"
