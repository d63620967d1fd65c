# Section 10.2.1 of the paper on a geared arm: the paper's robot with the rotor (reflected)
# inertia of harmonic drives, I_rotor N^2 with N = 100, in the plant and in the controller's
# model (a drive's datasheet gives it; campaigns/realistic.yaml disperses the plant's by
# +-20 %). Shoulders and elbow: a 200 Nm drive class, rotor 1.4e-5 kg m^2 -> 0.14 kg m^2;
# wrists: a drive sized for a 0.5 kg end-effector, rotor 2e-6 kg m^2 -> 0.02 kg m^2. The
# paper's link inertias of the wrists are 2.4e-4 - 1.3e-3 kg m^2, so the drives dominate there.
# Everything else is trapezoid.yaml.
name: trapezoid_geared
description: "10.2.1 trajectory on the paper's arm with harmonic-drive rotor inertia (modelled)"
robot:
  urdf: robots/paper_arm.urdf        # relative to config/, or absolute
  output_frame: ee_output
plant:
  masses: table3                     # the paper's true masses (Table 3)
  armature: {shoulder_z: 0.14, shoulder_y: 0.14, shoulder_x: 0.14, elbow_x: 0.14,
             wrist_z: 0.02, wrist_y: 0.02, wrist_x: 0.02}   # kg m^2
  substep: 0.005                     # RK4 sub-step [s]; vs 0.25 ms: 1.6e-9 m on 10.2.1
  dynamics: fast                     # the plant's route: fast, numba, numpy or paper
controller:
  masses: table2                     # the estimated masses (Table 2, as in the URDF)
  armature: {shoulder_z: 0.14, shoulder_y: 0.14, shoulder_x: 0.14, elbow_x: 0.14,
             wrist_z: 0.02, wrist_y: 0.02, wrist_x: 0.02}   # kg m^2
  dt: 0.01                           # control period [s], zero-order hold
  kp: 60
  kd: 15
  ki: 10
  w_t: 3.1622776601683795            # sqrt(10)
  lambda0: 200.0
  feedforward: corrected             # or: paper (eqs. 107 and 110 as printed)
  safety: "on"                       # guards of docs/safety.md; "off": the paper's law
  momentum: estimate                 # or six numbers [linear; angular]
  dynamics: fast                     # the model's route: fast, numba, numpy or paper (tensors, slower)
initial_state:
  base_translation: [0.0, 0.0, 0.0]  # Phi_1..3 [m] (z, y, x)
  base_rotation_deg: [0.0, 0.0, 0.0] # Phi_4..6 (z, y, x Euler angles)
  arm_deg: [0.0, 0.0, 60.0, -90.0, 0.0, 0.0, 0.0]   # Phi_7..13
  base_translation_rate: [0.0, 0.0, 0.0]
  base_rotation_rate: [0.2, 0.0, 0.0]               # dPhi_4 = 0.2 rad/s
  arm_rate_deg: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
trajectory:
  type: trapezoid
  linear_accel: [0.2, 0.2, 0.2]      # m/s^2 along the spatial x, y, z axes
  angular_accel: [0.09, 0.09, 0.09]  # rad/s^2 about the spatial x, y, z axes
  accel_time: 0.65
  blend_time: 0.1                    # half-cosine blends between the phases
  cruise_time: 0.75
duration: 3.45                       # 2.25 s trajectory + 1.2 s
