controller:
  ros__parameters:
    scenario: singularity_return
    wait_for_recorder: recorder
trajectory:
  ros__parameters:
    scenario: singularity_return
    wait_for_recorder: recorder
simulator:
  ros__parameters:
    scenario: singularity_return
    wait_for_recorder: recorder
    wait_for_subscribers: 3
    progress_period: 0.5
    exit_at_end: true
