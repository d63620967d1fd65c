# Realistic measurement and actuation errors for the paper's arm at 100 Hz (control period
# 10 ms), the masses nominal (the scenario's plant). Each figure below is a typical
# flight-hardware class value or follows from one; the sources are datasheet classes, not one
# product, so every sigma is drawn from a range covering the class.
name: sensors_actuators
description: "joint/base sensor noise, 0-2 period delay, actuator gain and offset errors"
success:
  final_position_error: 5.0e-3   # m (a few mm: the base position noise alone is 1-5 mm)
  final_rotation_error: 5.0e-3   # rad
  max_torque: 200.0              # Nm
  max_joint_speed: 5.0           # rad/s
converge:
  position_error: 5.0e-3
  rotation_error: 5.0e-3
sensors:
  # Absolute joint encoders of 17-20 bits: LSB 2 pi / 2^17 = 4.8e-5 rad, quantization sigma
  # LSB / sqrt(12) = 1.4e-5 rad, plus electrical noise and interpolation error: 2e-5 .. 1e-4 rad.
  joint_position_sigma: {dist: uniform, low: 2.0e-5, high: 1.0e-4}
  # Rates from differentiated encoders over one period: sqrt(2) sigma_q / dt = 0.003 .. 0.014
  # rad/s (filtered estimates do better): 2e-3 .. 1e-2 rad/s.
  joint_velocity_sigma: {dist: uniform, low: 2.0e-3, high: 1.0e-2}
  # Base position from relative navigation (camera/lidar against the target or a filter on
  # GNSS-less orbit ranging): 1 .. 5 mm at 100 Hz after filtering.
  base_position_sigma: {dist: uniform, low: 1.0e-3, high: 5.0e-3}
  # Star trackers: 1-10 arcsec cross-boresight, ~40 arcsec about the boresight, blended with
  # gyros: 2e-5 .. 2e-4 rad per axis.
  base_attitude_sigma: {dist: uniform, low: 2.0e-5, high: 2.0e-4}
  # Base linear velocity from the navigation filter: 0.2 .. 1 mm/s.
  base_linear_velocity_sigma: {dist: uniform, low: 2.0e-4, high: 1.0e-3}
  # Fibre-optic/MEMS gyros: angle random walk 0.001 .. 0.1 deg/sqrt(h) gives 3e-6 .. 3e-4 rad/s
  # at 100 Hz bandwidth; tactical/space FOG class: 1e-5 .. 1e-4 rad/s.
  base_angular_velocity_sigma: {dist: uniform, low: 1.0e-5, high: 1.0e-4}
  # Bus transfer + state estimation + command transfer: 0 .. 20 ms = 0 .. 2 control periods.
  delay_steps: {dist: uniform, low: 0, high: 2}
  # Motor torque constant tolerance (+-5..10 % over temperature, 3 sigma) and gear efficiency:
  # a gain error of sigma 3 % per joint.
  torque_scale: {dist: normal, mean: 1.0, sigma: 0.03}
  # Residual friction/cogging not compensated and current-sensor offset: sigma 0.2 Nm per joint
  # (0.1 % of the 200 Nm shoulder/elbow rating, 0.2 % of the wrists'). On 10.2.1 an offset on
  # one wrist joint of 2 mNm already leaves 0.2-0.7 m at 3.45 s (mostly self-motion), and
  # 0.2 Nm trips a wrist speed limit within 0.1 s: the wrists' reduced inertias are only
  # 2.4e-4 - 1.3e-3 kg m^2, and the safe law's null-space terms are accelerations through the
  # model, so their restoring torque there is tiny (a stronger S3 damping or a posture term
  # leaves 0/100, benchmarks/campaign_nullspace.py). Set it to fixed 0 to study the sensors
  # alone.
  torque_bias: {dist: normal, mean: 0.0, sigma: 0.2}
