# Section 10.2.2 of the paper: a linear-only trapezoid that drives the arm near a singularity
# (the elbow straightening); starts at rest (mu = 0). The SR-inverse (eqs. 126-128) limits torques.
name: singularity
description: "10.2.2 singularity accommodation with the damped least-squares inverse"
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
duration: 3.0
