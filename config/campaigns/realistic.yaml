# Realistic measurement and actuation for the paper's arm on geared drives, at 100 Hz: run it
# with the scenario that models the drives, `campaign trapezoid_geared -d realistic`. The plant
# masses are nominal (Table 3); what is dispersed is what a flight arm's sensors and drives
# leave uncertain after calibration. Each figure below names its source (a class of hardware,
# not one product, so each sigma is drawn from a range covering the class). The stress case
# with rates and offsets beyond this class is sensors_actuators.yaml (reported, not a target).
name: realistic
description: "flight-class sensors, 0-2 period delay, per-joint drive gain and offset, rotor inertia +-20 %"
success:
  final_position_error: 5.0e-3   # m
  final_rotation_error: 5.0e-3   # rad
  max_torque: 200.0              # Nm (the shoulder/elbow drives' rating)
  max_joint_speed: 5.0           # rad/s
converge:
  position_error: 5.0e-3
  rotation_error: 5.0e-3
sensors:
  # Absolute joint encoders of 17-20 bits: LSB 2 pi / 2^17 = 4.8e-5 rad, quantization sigma
  # LSB / sqrt(12) = 1.4e-5 rad, plus electrical noise and interpolation error.
  joint_position_sigma: {dist: uniform, low: 2.0e-5, high: 1.0e-4}
  # Rates as the drive electronics give them: the least-squares slope over the 10 ms period of
  # the encoder sampled at 1-4 kHz (N = 10-40 samples, sigma_q = 2e-5 rad) has sigma
  # sigma_q sqrt(12 / (N (N^2 - 1))) / dt_s = 1.1e-3 - 2.2e-3 rad/s; up to 3e-3 for the
  # noisier encoders. (sensors_actuators.yaml keeps the one-period difference, 2e-3 - 1e-2.)
  joint_velocity_sigma: {dist: uniform, low: 1.0e-3, high: 3.0e-3}
  # Base position from relative navigation (camera/lidar against the target): 1-5 mm.
  base_position_sigma: {dist: uniform, low: 1.0e-3, high: 5.0e-3}
  # Star trackers 1-10 arcsec cross-boresight, ~40 arcsec about it, blended with gyros.
  base_attitude_sigma: {dist: uniform, low: 2.0e-5, high: 2.0e-4}
  # Base linear velocity from the navigation filter: 0.2-1 mm/s.
  base_linear_velocity_sigma: {dist: uniform, low: 2.0e-4, high: 1.0e-3}
  # Tactical/space fibre-optic gyros at 100 Hz bandwidth: 1e-5 - 1e-4 rad/s.
  base_angular_velocity_sigma: {dist: uniform, low: 1.0e-5, high: 1.0e-4}
  # Bus transfer + state estimation + command transfer: 0-20 ms = 0-2 control periods.
  delay_steps: {dist: uniform, low: 0, high: 2}
joints:
  # Motor torque constant tolerance (+-5-10 % over temperature, 3 sigma) and gear efficiency:
  # sigma 3 % per joint, every drive.
  '*': {torque_scale: {dist: normal, mean: 1.0, sigma: 0.03}}
  # Offsets left after friction/cogging compensation and current-sensor calibration, sized per
  # drive class: 0.1 % of the 200 Nm shoulder/elbow rating (sigma 0.2 Nm); a wrist drive sized
  # for a 0.5 kg end-effector leaves 10-20 mNm (sigma 20 mNm). Rotor inertia: the datasheet
  # value of trapezoid_geared.yaml (0.14 / 0.02 kg m^2) within +-20 % (rotor, gear and
  # coupling tolerances; the controller's model keeps the datasheet value).
  shoulder_z: {torque_bias: {dist: normal, sigma: 0.2}, armature: {dist: uniform, low: 0.112, high: 0.168}}
  shoulder_y: {torque_bias: {dist: normal, sigma: 0.2}, armature: {dist: uniform, low: 0.112, high: 0.168}}
  shoulder_x: {torque_bias: {dist: normal, sigma: 0.2}, armature: {dist: uniform, low: 0.112, high: 0.168}}
  elbow_x: {torque_bias: {dist: normal, sigma: 0.2}, armature: {dist: uniform, low: 0.112, high: 0.168}}
  wrist_z: {torque_bias: {dist: normal, sigma: 0.02}, armature: {dist: uniform, low: 0.016, high: 0.024}}
  wrist_y: {torque_bias: {dist: normal, sigma: 0.02}, armature: {dist: uniform, low: 0.016, high: 0.024}}
  wrist_x: {torque_bias: {dist: normal, sigma: 0.02}, armature: {dist: uniform, low: 0.016, high: 0.024}}
