<?xml version="1.0"?>
<!--
  The reference spatial URVM of issue 13: a BlueROV2 Heavy carrying a Reach
  Alpha 5, written from the shared table (shared/vehicles/bluerov2-heavy-alpha5.md).
  URDF frames: x forward, y left, z up; urvm turns them into Fossen's body frame
  (x forward, y starboard, z down) on reading, see src/spatial/model.rs.

  Vehicle (base_link): mass 13.0 kg, centre of mass (0, 0, 0.011) m, inertia
  diag(0.26, 0.23, 0.37) kg m^2 (the published BlueROV2 Heavy + Reach figures).
  Buoyancy: 2 N above the vehicle's weight, 13.0 kg * 9.81 m/s^2 + 2 N =
  129.53 N, acting 0.02 m above the centre of mass, at (0, 0, 0.031) m (the
  `<buoyancy>` element is a urvm extension; other URDF tools ignore it). The
  arm's own buoyancy (its links are cylinders of radius 0.02 m, lengths 0.150,
  0.066, 0.145, 0.033, 0.110 m) is left to the dynamics.

  Mount (joint alpha_mount): the arm's base frame sits at (0.19, 0, -0.12) m,
  turned by rpy (0, pi/2, 0). Why: the Alpha 5's roll joint E (axis_e) and its
  stretched reach are along z of its base frame, so pitching that frame by
  +90 deg makes the arm reach forward (+x of the vehicle), in front of the
  camera, with joints D and C (axis y) horizontal so that the elbow works in
  the vehicle's vertical x-z plane. 0.19 m forward puts the base at the front
  of the frame (about 0.46 m long), 0.12 m down below its bottom plate, the
  usual place of a forward-facing arm on a BlueROV2 Heavy; with the base at
  the front the whole 0.4 m reach is ahead of the vehicle.

  Arm: the chain of the table. The gripper joint axis_a (prismatic, 0..0.015 m)
  is a branch off the arm (jaws_base -> push_rod): it is not an arm joint. Its
  velocity limit is not published; 0.05 m/s is a placeholder so that URDF 1.0
  readers accept the element. The jaws carry no published inertial.

  Tool frame (link tool): the jaws' grip point, 0.04 m beyond jaws_base along
  its z (an estimate: the table gives no jaw length).
-->
<robot name="bluerov2_heavy_alpha5">
  <buoyancy link="base_link" force="129.53" xyz="0 0 0.031"/>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.011" rpy="0 0 0"/>
      <mass value="13.0"/>
      <inertia ixx="0.26" ixy="0" ixz="0" iyy="0.23" iyz="0" izz="0.37"/>
    </inertial>
  </link>

  <link name="alpha_base_link"/>
  <joint name="alpha_mount" type="fixed">
    <parent link="base_link"/>
    <child link="alpha_base_link"/>
    <origin xyz="0.19 0 -0.12" rpy="0 1.5707963267948966 0"/>
  </joint>

  <link name="m3_inline">
    <inertial>
      <origin xyz="-0.075 -0.006 -0.003" rpy="0 0 0"/>
      <mass value="0.341"/>
      <inertia ixx="83.66e-6" ixy="14.45e-6" ixz="-38.27e-6" iyy="998.81e-6" iyz="3.14e-6" izz="1003.60e-6"/>
    </inertial>
  </link>
  <joint name="m3_inline_joint" type="fixed">
    <parent link="alpha_base_link"/>
    <child link="m3_inline"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="m2_1_1">
    <inertial>
      <origin xyz="0.005 -0.001 0.016" rpy="0 0 0"/>
      <mass value="0.194"/>
      <inertia ixx="139.1e-6" ixy="-5.97e-6" ixz="-38.48e-6" iyy="158.49e-6" iyz="-6.1e-6" izz="61.96e-6"/>
    </inertial>
  </link>
  <joint name="axis_e" type="revolute">
    <parent link="m3_inline"/>
    <child link="m2_1_1"/>
    <origin xyz="0 0 0.014" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="6.3" effort="9.0" velocity="0.5"/>
  </joint>

  <link name="m2_joint">
    <inertial>
      <origin xyz="0.073563 -0.000091 -0.000734" rpy="0 0 0"/>
      <mass value="0.429"/>
      <inertia ixx="86.77e-6" ixy="73.13e-6" ixz="-13.16e-6" iyy="868.23e-6" iyz="0.03e-6" izz="891.46e-6"/>
    </inertial>
  </link>
  <joint name="axis_d" type="revolute">
    <parent link="m2_1_1"/>
    <child link="m2_joint"/>
    <origin xyz="-0.02 0 0.033" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="3.8" effort="9.0" velocity="0.5"/>
  </joint>

  <link name="m2_1_2">
    <inertial>
      <origin xyz="0.017 -0.026 0.002" rpy="0 0 0"/>
      <mass value="0.115"/>
      <inertia ixx="41.8e-6" ixy="10.17e-6" ixz="4.91e-6" iyy="28.3e-6" iyz="-5.98e-6" izz="45.02e-6"/>
    </inertial>
  </link>
  <joint name="axis_c" type="revolute">
    <parent link="m2_joint"/>
    <child link="m2_1_2"/>
    <origin xyz="-0.04 0 -0.1453" rpy="0 0 3.14159"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="3.5" effort="9.0" velocity="0.5"/>
  </joint>

  <link name="m1">
    <inertial>
      <origin xyz="-0.00003 -0.003 -0.098" rpy="0 0 0"/>
      <mass value="0.333"/>
      <inertia ixx="507.87e-6" ixy="-1.97e-6" ixz="4.98e-6" iyy="535.87e-6" iyz="97.9e-6" izz="76.0e-6"/>
    </inertial>
  </link>
  <joint name="axis_b" type="revolute">
    <parent link="m2_1_2"/>
    <child link="m1"/>
    <origin xyz="0.02 0 0.033" rpy="0 0 2.09439"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="6.2" effort="9.0" velocity="0.5"/>
  </joint>

  <link name="jaws_base"/>
  <joint name="jaws" type="fixed">
    <parent link="m1"/>
    <child link="jaws_base"/>
    <origin xyz="0 0 0.09975" rpy="0 0 0"/>
  </joint>

  <link name="push_rod"/>
  <joint name="axis_a" type="prismatic">
    <parent link="jaws_base"/>
    <child link="push_rod"/>
    <origin xyz="0 0 0.009" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.015" effort="10" velocity="0.05"/>
  </joint>

  <link name="tool"/>
  <joint name="tool_joint" type="fixed">
    <parent link="jaws_base"/>
    <child link="tool"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
</robot>
