#!/usr/bin/env bash
# Build the ROS 2 interface packages the PyPI wheels lack, with colcon and the wheels' rosidl
# toolchain, into .venv/ros_interfaces:
#   tf2_msgs (TFMessage, for /tf and /tf_static), and
#   composition_interfaces (LoadNode, UnloadNode, ListNodes: launch_ros imports it when it loads
#   a Python launch file, so `ros2 launch` runs where the launch packages are installed).
# Each is skipped when already importable (a ROS install, or an earlier build).
# The definitions are upstream's interfaces (ros2/geometry2 tf2_msgs/msg/TFMessage.msg; ros2/
# rcl_interfaces composition_interfaces/srv/*.srv: the same fields, names and types) and the
# package names are upstream's, so the type names and RIHS01 hashes match real consumers.
# Usage: scripts/build_interfaces.sh   (after scripts/setup_venv.sh; needs cmake, a C/C++
# compiler; ~20 s per package on 2 cores). scripts/ros_env.sh puts the result on the paths.
set -eo pipefail
cd "$(dirname "$0")/.."
VENV=$(cd .venv && pwd -P)
PREFIX="$VENV/ros_interfaces"
source scripts/ros_env.sh
missing=()
"$VENV/bin/python" -c "import tf2_msgs.msg" 2>/dev/null || missing+=(tf2_msgs)
"$VENV/bin/python" -c "import composition_interfaces.srv" 2>/dev/null \
  || missing+=(composition_interfaces)
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"

# The wheels' exported CMake targets name the include directories of the machine that built
# them; point them at this venv's Python and numpy headers.
py_inc=$("$VENV/bin/python" -c "import sysconfig; print(sysconfig.get_paths()['include'])")
np_inc=$("$VENV/bin/python" -c "import numpy; print(numpy.get_include())")
# (none left after an earlier build: grep finds nothing, which is no error here)
{ grep -rlE "/opt/python/cp311-cp311/include/python3.11|/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/(_core|core)/include" \
    "$VENV"/share/*/cmake 2>/dev/null || true; } | while read -r f; do
  sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$py_inc#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_inc#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/core/include#$np_inc#g" \
         "$f"
done

work="$VENV/ros_interfaces_build"

# package.xml of an interface package: package_xml NAME VERSION DESCRIPTION DEPENDS...
package_xml() {
  local name=$1 version=$2 description=$3; shift 3
  echo '<?xml version="1.0"?>'
  echo '<package format="3">'
  echo "  <name>$name</name>"
  echo "  <version>$version</version>"
  echo "  <description>$description</description>"
  echo '  <maintainer email="none@example.com">spacemanip_ros</maintainer>'
  echo '  <license>BSD</license>'
  echo '  <buildtool_depend>ament_cmake</buildtool_depend>'
  echo '  <buildtool_depend>rosidl_default_generators</buildtool_depend>'
  for dep in "$@"; do echo "  <depend>$dep</depend>"; done
  echo '  <exec_depend>rosidl_default_runtime</exec_depend>'
  echo '  <member_of_group>rosidl_interface_packages</member_of_group>'
  echo '  <export><build_type>ament_cmake</build_type></export>'
  echo '</package>'
}

# CMakeLists.txt: cmake_lists NAME "FILES" DEPENDS...
cmake_lists() {
  local name=$1 files=$2; shift 2
  echo 'cmake_minimum_required(VERSION 3.5)'
  echo "project($name)"
  echo 'find_package(ament_cmake REQUIRED)'
  echo 'find_package(rosidl_default_generators REQUIRED)'
  for dep in "$@"; do echo "find_package($dep REQUIRED)"; done
  echo "rosidl_generate_interfaces(\${PROJECT_NAME} $files DEPENDENCIES $*)"
  echo 'ament_package()'
}

for name in "${missing[@]}"; do
  pkg="$work/src/$name"
  case $name in
    tf2_msgs)
      mkdir -p "$pkg/msg"
      echo "geometry_msgs/TransformStamped[] transforms" > "$pkg/msg/TFMessage.msg"
      package_xml tf2_msgs 0.36.0 "tf2_msgs (TFMessage only), built from the PyPI rosidl wheels" \
        builtin_interfaces geometry_msgs > "$pkg/package.xml"
      cmake_lists tf2_msgs '"msg/TFMessage.msg"' builtin_interfaces geometry_msgs \
        > "$pkg/CMakeLists.txt" ;;
    composition_interfaces)
      mkdir -p "$pkg/srv"
      printf '%s\n' "string package_name" "string plugin_name" "string node_name" \
        "string node_namespace" "uint8 log_level" "string[] remap_rules" \
        "rcl_interfaces/Parameter[] parameters" "rcl_interfaces/Parameter[] extra_arguments" \
        "---" "bool success" "string error_message" "string full_node_name" \
        "uint64 unique_id" > "$pkg/srv/LoadNode.srv"
      printf '%s\n' "uint64 unique_id" "---" "bool success" "string error_message" \
        > "$pkg/srv/UnloadNode.srv"
      printf '%s\n' "---" "string[] full_node_names" "uint64[] unique_ids" \
        > "$pkg/srv/ListNodes.srv"
      package_xml composition_interfaces 1.2.1 \
        "composition_interfaces, built from the PyPI rosidl wheels" rcl_interfaces \
        > "$pkg/package.xml"
      cmake_lists composition_interfaces \
        '"srv/ListNodes.srv" "srv/LoadNode.srv" "srv/UnloadNode.srv"' rcl_interfaces \
        > "$pkg/CMakeLists.txt" ;;
  esac
done
(cd "$work" && "$VENV/bin/colcon" --log-base "$work/log" build --merge-install \
    --build-base "$work/build" --install-base "$PREFIX" \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" >/dev/null) || {
  echo "build_interfaces.sh: colcon build of ${missing[*]} failed (log: $work/log)" >&2
  exit 1; }
source scripts/ros_env.sh
"$VENV/bin/python" -c "import tf2_msgs.msg, composition_interfaces.srv" \
  && echo "${missing[*]} built into $PREFIX"
