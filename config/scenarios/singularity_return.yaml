# Out and back through the singular region: section 10.2.2's path (the target leaves reach at
# about 1.5 s), at rest at 2.75 s, then from 3.0 s the same path reversed, back at the start pose
# at 5.75 s, held to 8 s. The controller must come back and re-converge (docs/safety.md).
name: singularity_return
description: "10.2.2 out of reach and back: re-convergence after the singular region"
robot:
  urdf: robots/paper_arm.urdf
  output_frame: ee_output
plant:
  masses: table3
  substep: 0.005
  dynamics: fast                     # the plant's route: fast, numba, numpy or paper
controller:
  masses: table2
  dt: 0.01
  kp: 60
  kd: 15
  ki: 10
  w_t: 3.1622776601683795
  lambda0: 200.0
  feedforward: corrected
  safety: "on"                       # guards of docs/safety.md; "off": the paper's law
  momentum: estimate
  dynamics: fast                     # the model's route: fast, numba, numpy or paper (tensors, slower)
initial_state:
  base_translation: [0.0, 0.0, 0.0]
  base_rotation_deg: [-28.0, 20.0, 15.0]
  arm_deg: [90.0, 20.0, -25.0, -60.0, 0.0, 0.0, 0.0]
  base_translation_rate: [0.0, 0.0, 0.0]
  base_rotation_rate: [0.0, 0.0, 0.0]
  arm_rate_deg: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
trajectory:
  type: trapezoid
  linear_accel: [-0.4, -0.4, -0.4]   # "decelerates by 0.4 m/s^2 ... along all axes"
  angular_accel: [0.0, 0.0, 0.0]     # orientation held
  accel_time: 1.25
  blend_time: 0.0
  cruise_time: 0.25
  return_time: 3.0                   # reversed path from here: back at rest at 5.75 s
duration: 8.0
