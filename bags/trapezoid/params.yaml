/**/simulator:
  ros__parameters:
    scenario: trapezoid
    mode: lockstep
    wait_for_subscribers: 3
    command_timeout: 1.0
    progress_period: 0.5
    wait_for_recorder: recorder
    exit_at_end: true
/**/controller:
  ros__parameters:
    scenario: trapezoid
    sync: exact
    input_timeout: 1.0
    wait_for_recorder: recorder
/**/trajectory:
  ros__parameters:
    scenario: trapezoid
    wait_for_recorder: recorder
