<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the spacemanip_ros node processes (applied by nodes/common.py unless
  FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE is set).

  Reliable writers announce what they hold (HEARTBEAT) every 0.1 s instead of Fast DDS's
  default 3 s. Readers acknowledge and ask for lost samples only in answer to a heartbeat,
  so with 3 s a sample lost once (a full shared-memory queue on a loaded machine, a network
  partition) held every later sample of its reader back for up to 3 s, and a node ending
  right after its last messages (the simulator at the end of a run) could not know them
  received. Only this setting changes; ROS QoS still sets history, depth, reliability and
  durability.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="spacemanip_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
