# Node parameters of the "singularity" scenario (ROS 2 format: --ros-args --params-file THIS).
# Keys use the /** wildcard, so the file applies under any namespace (__ns:=/robot1).
# The scenario file supplies models, initial state, periods and gains; set a parameter here to
# override it (docs/nodes.md "Parameters" lists them; `ros2 param describe` gives the details).
/**/simulator:
  ros__parameters:
    scenario: singularity
    mode: lockstep               # or realtime
    wait_for_subscribers: 2      # controller and trajectory (3 with a recorder); logged
    command_timeout: 1.0         # wall seconds, then zero torque (reported)
    progress_period: 0.5
/**/controller:
  ros__parameters:
    scenario: singularity
    sync: exact                  # lockstep pairing by stamp; "latest" for foreign sources
    input_timeout: 1.0
/**/trajectory:
  ros__parameters:
    scenario: singularity
