# A live robot (ROS 2 format: --ros-args --params-file THIS): no scenario, so no end time —
# the simulator runs until stopped (duration 0), on the wall clock, quietly
# (no progress lines; its /diagnostics carry t and step). The trajectory node holds the start
# pose until a goal arrives on ee/goal. Keys use the /** wildcard, so the file applies under
# any namespace (__ns:=/robot1), e.g. the two-robot example of docs/nodes.md.
# The models are the paper's (plant Table 3, controller Table 2, the default gains); the start
# is the paper's arm pose at rest (zero momentum, so a held pose stays reachable).
/**/simulator:
  ros__parameters:
    arm_deg: [0.0, 0.0, 60.0, -90.0, 0.0, 0.0, 0.0]
    mode: realtime               # sim time = wall time, for viewers and other stacks
    duration: 0.0                # until stopped
    progress_period: 0.0         # no progress lines
    limit_action: brake          # a joint over its velocity limit: zero torque, keep running
    wait_for_subscribers: 2      # controller and trajectory (3 with a recorder); logged
    command_timeout: 1.0         # wall seconds, then zero torque (reported)
/**/controller:
  ros__parameters:
    sync: latest                 # realtime: the newest state
    input_timeout: 1.0           # stale input: zero torque, said once until input returns
/**/trajectory:
  ros__parameters:
    arm_deg: [0.0, 0.0, 60.0, -90.0, 0.0, 0.0, 0.0]
