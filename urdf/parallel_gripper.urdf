<?xml version="1.0"?>
<!--
  rheograsp parallel gripper: two prismatic fingers, 0-40 mm travel each
  (0-80 mm opening), the right finger a <mimic> of the left.

  Frames (REP 103): base_link at the flange, z along the approach direction
  (towards the fingertips), y the closing axis, x = y cross z.
  A finger's joint value q is its distance from the fully closed position:
  q = 0 pads touching at y = 0, q = 0.04 m fully open. The inner pad faces sit
  at y = +q (left) and y = -q (right) in base_link.

  Grip: one drive moves both fingers (the mimic joint is geared, not
  actuated). The leader's effort limit is a generalized force on q: a
  squeeze with force F on each pad loads it with F + F = 2F, so the
  140 N limit gives the 70 N continuous grip force of common parallel
  grippers (e.g. Franka Hand: 70 N continuous, 80 mm stroke).
  Masses: 0.75 kg housing, 60 g per finger (aluminium finger, rubber pad);
  inertias are those of the boxes about their centres.
-->
<robot name="rheograsp_parallel_gripper">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="0.75"/>
      <inertia ixx="0.00120625" ixy="0" ixz="0" iyy="0.00053125" iyz="0" izz="0.001125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.06 0.12 0.07"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><box size="0.06 0.12 0.07"/></geometry>
    </collision>
  </link>

  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.0065 0.025" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.3345e-5" ixy="0" ixz="0" iyy="1.45e-5" iyz="0" izz="2.845e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0.008 0.025" rpy="0 0 0"/>
      <geometry><box size="0.02 0.01 0.05"/></geometry>
    </visual>
    <collision name="left_finger_body">
      <origin xyz="0 0.008 0.025" rpy="0 0 0"/>
      <geometry><box size="0.02 0.01 0.05"/></geometry>
    </collision>
    <collision name="left_pad">
      <origin xyz="0 0.0015 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.003 0.02"/></geometry>
    </collision>
  </link>

  <link name="right_finger">
    <inertial>
      <origin xyz="0 -0.0065 0.025" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.3345e-5" ixy="0" ixz="0" iyy="1.45e-5" iyz="0" izz="2.845e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.008 0.025" rpy="0 0 0"/>
      <geometry><box size="0.02 0.01 0.05"/></geometry>
    </visual>
    <collision name="right_finger_body">
      <origin xyz="0 -0.008 0.025" rpy="0 0 0"/>
      <geometry><box size="0.02 0.01 0.05"/></geometry>
    </collision>
    <collision name="right_pad">
      <origin xyz="0 -0.0015 0.04" rpy="0 0 0"/>
      <geometry><box size="0.02 0.003 0.02"/></geometry>
    </collision>
  </link>

  <!-- The point midway between the pad centres, for grasp planning. -->
  <link name="grasp_center"/>

  <joint name="left_finger_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="left_finger"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="140" velocity="0.1"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <joint name="right_finger_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="right_finger"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="140" velocity="0.1"/>
    <mimic joint="left_finger_joint" multiplier="1" offset="0"/>
  </joint>

  <joint name="grasp_center_joint" type="fixed">
    <parent link="base_link"/>
    <child link="grasp_center"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
  </joint>
</robot>
