<?xml version="1.0"?>
<!--
  The 7-DOF shoulder-elbow-wrist space manipulator of the paper, section 10.1 and Table 2
  ("Singularity-Robust Full-Pose Workspace Control of Space Manipulators with Non-Zero Momentum").

  Reading of the geometry (see README, "Robot model"):
  * World frame = base centre of mass at the zero configuration (eq. 130); every link frame is
    aligned with it at the zero configuration.
  * Table 2 sizes (l, w, h) are measured along (y, x, z); URDF box sizes are (x, y, z) = (w, l, h).
    Inertias follow eq. (129): Ixx = m/12 (l^2 + h^2), Iyy = m/12 (w^2 + h^2), Izz = m/12 (l^2 + w^2).
  * Joint axes pass through the points r_7 ... r_13 of section 10.1; the joint bodies' centres of
    mass sit on those points (bodies 1-3 at r_7, r_8, r_9; bodies 6-8 at r_11, r_12, r_13).
    Links 1 and 2 are centred between their joints.
  * Link 1 is rigidly attached to shoulder body 3, the end-effector to wrist body 8 (fixed joints):
    10 bodies, 13 DOF (6 base + 7 arm).
  * The output frame ee_output and the end-effector centre of mass sit at the wrist point
    r_13 = [0.14, 4.5, 0.64]. This reproduces eq. (131); the text's p_end-effector = [0.14, 4.55, 0.64]
    does not (it is 4.5 cm off).
  * Effort limits are not given in the paper; the values below are this package's choice, wide
    enough for both scenarios of section 10.2.
-->
<robot name="paper_space_manipulator">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="200"/>
      <inertia ixx="33.333333333333333" ixy="0" ixz="0" iyy="33.333333333333333" iyz="0" izz="33.333333333333333"/>
    </inertial>
    <visual><geometry><box size="1 1 1"/></geometry></visual>
  </link>

  <!-- Shoulder: spherical joint as three revolute joints z, y, x (Phi_7, Phi_8, Phi_9) -->
  <joint name="shoulder_z" type="revolute">
    <parent link="base_link"/><child link="shoulder_z_link"/>
    <origin xyz="0 0.5 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>
  <link name="shoulder_z_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000520833333333" ixy="0" ixz="0" iyy="0.000833333333333" iyz="0" izz="0.000520833333333"/>
    </inertial>
    <visual><geometry><box size="0.1 0.05 0.1"/></geometry></visual>
  </link>
  <joint name="shoulder_y" type="revolute">
    <parent link="shoulder_z_link"/><child link="shoulder_y_link"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>
  <link name="shoulder_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000520833333333" ixy="0" ixz="0" iyy="0.000833333333333" iyz="0" izz="0.000520833333333"/>
    </inertial>
    <visual><geometry><box size="0.1 0.05 0.1"/></geometry></visual>
  </link>
  <joint name="shoulder_x" type="revolute">
    <parent link="shoulder_y_link"/><child link="shoulder_x_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>
  <link name="shoulder_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000520833333333" ixy="0" ixz="0" iyy="0.000833333333333" iyz="0" izz="0.000520833333333"/>
    </inertial>
    <visual><geometry><box size="0.1 0.05 0.1"/></geometry></visual>
  </link>

  <!-- Link 1 (body 4), rigidly attached to shoulder body 3, centred between r_9 and r_10 -->
  <joint name="link1_mount" type="fixed">
    <parent link="shoulder_x_link"/><child link="link1"/>
    <origin xyz="0 1.0 0" rpy="0 0 0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.668333333333333" ixy="0" ixz="0" iyy="0.003333333333333" iyz="0" izz="0.668333333333333"/>
    </inertial>
    <visual><geometry><box size="0.1 2 0.1"/></geometry></visual>
  </link>

  <!-- Elbow (Phi_10), about x through r_10 = [0.1, 2.5, 0.6] -->
  <joint name="elbow_x" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 1.0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="200" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 1.0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.668333333333333" ixy="0" ixz="0" iyy="0.003333333333333" iyz="0" izz="0.668333333333333"/>
    </inertial>
    <visual><origin xyz="0 1.0 0" rpy="0 0 0"/><geometry><box size="0.1 2 0.1"/></geometry></visual>
  </link>

  <!-- Wrist: spherical joint as three revolute joints z, y, x (Phi_11, Phi_12, Phi_13) -->
  <joint name="wrist_z" type="revolute">
    <parent link="link2"/><child link="wrist_z_link"/>
    <origin xyz="0 2.0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>
  </joint>
  <link name="wrist_z_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000026666666667" ixy="0" ixz="0" iyy="0.000026666666667" iyz="0" izz="0.000026666666667"/>
    </inertial>
    <visual><geometry><box size="0.04 0.04 0.04"/></geometry></visual>
  </link>
  <joint name="wrist_y" type="revolute">
    <parent link="wrist_z_link"/><child link="wrist_y_link"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>
  </joint>
  <link name="wrist_y_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000026666666667" ixy="0" ixz="0" iyy="0.000026666666667" iyz="0" izz="0.000026666666667"/>
    </inertial>
    <visual><geometry><box size="0.04 0.04 0.04"/></geometry></visual>
  </link>
  <joint name="wrist_x" type="revolute">
    <parent link="wrist_y_link"/><child link="wrist_x_link"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14159" upper="3.14159" effort="100" velocity="10"/>
  </joint>
  <link name="wrist_x_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000026666666667" ixy="0" ixz="0" iyy="0.000026666666667" iyz="0" izz="0.000026666666667"/>
    </inertial>
    <visual><geometry><box size="0.04 0.04 0.04"/></geometry></visual>
  </link>

  <!-- End-effector (body 9), rigidly attached to wrist body 8, centre of mass at r_13 -->
  <joint name="end_effector_mount" type="fixed">
    <parent link="wrist_x_link"/><child link="end_effector"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="end_effector">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000208333333333" ixy="0" ixz="0" iyy="0.000208333333333" iyz="0" izz="0.000208333333333"/>
    </inertial>
    <visual><geometry><box size="0.05 0.05 0.05"/></geometry></visual>
  </link>

  <!-- Controlled output frame g_sN (eq. 14), at the wrist point r_13 -->
  <joint name="ee_output_mount" type="fixed">
    <parent link="end_effector"/><child link="ee_output"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="ee_output"/>
</robot>
