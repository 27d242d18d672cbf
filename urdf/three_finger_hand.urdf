<?xml version="1.0"?>
<!--
  rheograsp three-finger hand: a palm with three fingers in one plane
  (the x-z plane of palm_link), two revolute phalanges each, like the hand
  grasping the two-material semicircle of thesis Fig. 4.3: two long side
  fingers that curl around an object and a short middle finger (a thumb
  opposing the palm) that presses on its top.

  Frames (REP 103): palm_link z up, fingers hanging along -z from the palm's
  lower face (z = 0) at x = -0.06 (left), 0 (middle), +0.06 (right).
  Positive proximal/distal angles curl the left and right fingers towards
  the middle (axes -y and +y); the middle finger swings about +y.
  The plane y = 0 cuts all three fingers: the closing plane for 2D trials.

  Side fingers: proximal 45 mm, distal 35 mm with a 8 mm radius fingertip
  (88 mm reach). Middle finger: proximal 30 mm, distal 25 mm, the same
  fingertip (63 mm reach): with equal fingers the middle one, nearest the
  object, would always touch first and the side fingertips could not get
  below the top of a dome (they rise as they curl); 25 mm shorter, the side
  fingertips reach the flanks of a 60 mm dome whose top the straight middle
  finger touches (config/grasp/three-finger-semicircle.toml).
  Masses: palm 0.4 kg; side proximal 30 g, distal 20 g; middle proximal
  20 g, distal 15 g (aluminium, rubber skin); inertias are those of the
  boxes about their centres.
  Efforts: 1.5 N m proximal (about 33 N at 45 mm), 0.8 N m distal;
  velocity 2 rad/s, like small servo-driven research hands.
-->
<robot name="rheograsp_three_finger_hand">
  <link name="palm_link">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="4.3333e-5" ixy="0" ixz="0" iyy="8.6667e-4" iyz="0" izz="8.8333e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.16 0.03 0.02"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><box size="0.16 0.03 0.02"/></geometry>
    </collision>
  </link>

  <link name="left_proximal">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.0625e-6" ixy="0" ixz="0" iyy="5.7025e-6" iyz="0" izz="1.64e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.045"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.045"/></geometry>
    </collision>
  </link>
  <link name="left_distal">
    <inertial>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.708e-6" ixy="0" ixz="0" iyy="2.368e-6" iyz="0" izz="9.93e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.035"/></geometry>
    </visual>
    <collision name="left_distal_body">
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.035"/></geometry>
    </collision>
    <collision name="left_fingertip">
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="left_proximal_joint" type="revolute">
    <parent link="palm_link"/>
    <child link="left_proximal"/>
    <origin xyz="-0.06 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.5708" effort="1.5" velocity="2.0"/>
  </joint>
  <joint name="left_distal_joint" type="revolute">
    <parent link="left_proximal"/>
    <child link="left_distal"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.5708" effort="0.8" velocity="2.0"/>
  </joint>

  <link name="middle_proximal">
    <inertial>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.1667e-6" ixy="0" ixz="0" iyy="1.9267e-6" iyz="0" izz="1.0933e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.03"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.03"/></geometry>
    </collision>
  </link>
  <link name="middle_distal">
    <inertial>
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="1.2813e-6" ixy="0" ixz="0" iyy="1.0263e-6" iyz="0" izz="7.45e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.025"/></geometry>
    </visual>
    <collision name="middle_distal_body">
      <origin xyz="0 0 -0.0125" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.025"/></geometry>
    </collision>
    <collision name="middle_fingertip">
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="middle_proximal_joint" type="revolute">
    <parent link="palm_link"/>
    <child link="middle_proximal"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.6" effort="1.5" velocity="2.0"/>
  </joint>
  <joint name="middle_distal_joint" type="revolute">
    <parent link="middle_proximal"/>
    <child link="middle_distal"/>
    <origin xyz="0 0 -0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="1.0" effort="0.8" velocity="2.0"/>
  </joint>

  <link name="right_proximal">
    <inertial>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.0625e-6" ixy="0" ixz="0" iyy="5.7025e-6" iyz="0" izz="1.64e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.045"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0225" rpy="0 0 0"/>
      <geometry><box size="0.016 0.02 0.045"/></geometry>
    </collision>
  </link>
  <link name="right_distal">
    <inertial>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2.708e-6" ixy="0" ixz="0" iyy="2.368e-6" iyz="0" izz="9.93e-7"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.035"/></geometry>
    </visual>
    <collision name="right_distal_body">
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><box size="0.014 0.02 0.035"/></geometry>
    </collision>
    <collision name="right_fingertip">
      <origin xyz="0 0 -0.035" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
    </collision>
  </link>
  <joint name="right_proximal_joint" type="revolute">
    <parent link="palm_link"/>
    <child link="right_proximal"/>
    <origin xyz="0.06 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.5708" effort="1.5" velocity="2.0"/>
  </joint>
  <joint name="right_distal_joint" type="revolute">
    <parent link="right_proximal"/>
    <child link="right_distal"/>
    <origin xyz="0 0 -0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="1.5708" effort="0.8" velocity="2.0"/>
  </joint>
</robot>
