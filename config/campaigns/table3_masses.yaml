# The paper's mass uncertainty as a dispersion (section 10.2): the plant is drawn about the
# controller's estimate (nominal_plant: controller, Table 2 for 10.2.1), every body's mass and
# inertia scaled by independent uniform factors in [0.8, 1.2]; the controller keeps Table 2.
#
# Width: Table 3 / Table 2 mass ratios are 0.816 (shoulder_y_link) ... 1.19 (wrist_y_link)
# (base 1.145, link1 1.107, link2 1.183, end_effector 1.17, the other joint bodies 0.88-0.89),
# so +-20 % about Table 2 covers every ratio the paper chose, for each link independently, and
# the paper's own plant (Table 3) is one point of this box. (Scaling Table 3 instead, as this
# file did before, gives plant/controller ratios of 0.65-1.43: a wider uncertainty than the
# paper's; write nominal_plant: plant for a dispersion about the scenario's plant.)
# The inertia is scaled independently of the mass (an uncertain mass distribution, not only an
# uncertain density: eq. 129 ties them for ideal boxes only, and Table 3 keeps that tie).
name: table3_masses
description: "masses and inertias of every body +-20 % about the controller's Table 2 (uniform, independent): every plant as far from the estimate as Table 3 is"
nominal_plant: controller      # the factors multiply the controller's model (its estimate)
success:                       # every criterion must hold, and the run must not stop early
  final_position_error: 1.0e-3   # m, true output pose vs the reference at the last instant
  final_rotation_error: 1.0e-3   # rad
  max_torque: 200.0              # Nm, largest commanded |tau| of any joint (the shoulder limit)
  max_joint_speed: 5.0           # rad/s, half the URDF velocity limit
converge:                      # time to converge: the errors stay below these from then on
  position_error: 1.0e-3         # m
  rotation_error: 1.0e-3         # rad
links:
  "*":
    mass_scale: {dist: uniform, low: 0.8, high: 1.2}
    inertia_scale: {dist: uniform, low: 0.8, high: 1.2}
