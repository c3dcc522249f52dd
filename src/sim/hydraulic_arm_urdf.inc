// Generated from datasets/robots/hydraulic_arm.urdf; a test checks that the two are identical.
// After editing the URDF, regenerate as docs/simulate.md ("The hydraulic arm") shows.
R"URDF(<?xml version="1.0"?>
<!--
  dynid's heavy-duty hydraulic 7-DoF manipulator, the simulated robot of the LSTM study
  (papers: lstm_hydraulic_manipulator.txt), whose manipulator's parameters were not published.
  The numbers below are dynid's choice for a 1.1 t liner-handling arm of the study's kind
  (turret, boom, stick, forearm roll, wrist pitch and yaw, tool roll); `dynid simulate
  hydraulic_arm` loads an identical copy compiled into the program (a test keeps the two equal).

  Frames: z up; the boom, stick and wrist links extend along their frame's +x. A positive j2
  or j3 rotation (about +y) lowers the next link. Inertias are about each link's centre of mass
  in the link frame, from solid shapes: turret a 0.8 x 0.8 x 0.6 m box; boom, stick and tool
  slender tubes (I_yy = I_zz = m L^2/12, I_xx = m r^2/2); the wrist links short cylinders.
  Masses [kg]: turret 400, boom 220, stick 130, forearm 70, wrist pitch 45, wrist yaw 30,
  tool with its gripper 80; total moving 975 kg. Centres of mass lie slightly off the link
  axes (a few cm in y and z) as hoses, valves and cylinders do, so the first moments are
  excited in every direction.
  Limits: position [rad], velocity [rad/s] (hydraulic cylinders and motors are slow), effort
  [Nm] (the actuators' capacity). Actuator friction (Coulomb, viscous) and the torque sensors'
  noise are simulator keys (docs/simulate.md), not part of this file.
-->
<robot name="dynid_hydraulic_arm">
  <link name="base_link"/>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0.8" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="0.5" effort="40000"/>
  </joint>
  <link name="turret">
    <inertial>
      <origin xyz="0.1 0.02 0.25" rpy="0 0 0"/>
      <mass value="400"/>
      <inertia ixx="33.33" ixy="0" ixz="0" iyy="33.33" iyz="0" izz="42.67"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="turret"/>
    <child link="boom"/>
    <origin xyz="0.3 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="0.6" velocity="0.4" effort="80000"/>
  </joint>
  <link name="boom">
    <inertial>
      <origin xyz="0.8 0.01 0.06" rpy="0 0 0"/>
      <mass value="220"/>
      <inertia ixx="2.48" ixy="0" ixz="0" iyy="46.93" iyz="0" izz="46.93"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="boom"/>
    <child link="stick"/>
    <origin xyz="1.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.4" upper="2.2" velocity="0.5" effort="40000"/>
  </joint>
  <link name="stick">
    <inertial>
      <origin xyz="0.55 -0.02 0.04" rpy="0 0 0"/>
      <mass value="130"/>
      <inertia ixx="1.04" ixy="0" ixz="0" iyy="15.6" iyz="0" izz="15.6"/>
    </inertial>
  </link>

  <joint name="j4" type="revolute">
    <parent link="stick"/>
    <child link="forearm"/>
    <origin xyz="1.2 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" velocity="0.8" effort="10000"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0.03 -0.02" rpy="0 0 0"/>
      <mass value="70"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.9" iyz="0" izz="0.9"/>
    </inertial>
  </link>

  <joint name="j5" type="revolute">
    <parent link="forearm"/>
    <child link="wrist_pitch"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="1.6" velocity="0.8" effort="8000"/>
  </joint>
  <link name="wrist_pitch">
    <inertial>
      <origin xyz="0.12 -0.01 0.03" rpy="0 0 0"/>
      <mass value="45"/>
      <inertia ixx="0.25" ixy="0" ixz="0" iyy="0.45" iyz="0" izz="0.45"/>
    </inertial>
  </link>

  <joint name="j6" type="revolute">
    <parent link="wrist_pitch"/>
    <child link="wrist_yaw"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.6" upper="1.6" velocity="1.0" effort="4000"/>
  </joint>
  <link name="wrist_yaw">
    <inertial>
      <origin xyz="0.08 0.02 0.01" rpy="0 0 0"/>
      <mass value="30"/>
      <inertia ixx="0.12" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
  </link>

  <joint name="j7" type="revolute">
    <parent link="wrist_yaw"/>
    <child link="tool"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.0" upper="3.0" velocity="1.2" effort="3000"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0.18 0.015 -0.03" rpy="0 0 0"/>
      <mass value="80"/>
      <inertia ixx="0.8" ixy="0" ixz="0" iyy="1.4" iyz="0" izz="1.4"/>
    </inertial>
  </link>

  <joint name="tool_tip_joint" type="fixed">
    <parent link="tool"/>
    <child link="tool_tip"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool_tip"/>
</robot>
)URDF"
