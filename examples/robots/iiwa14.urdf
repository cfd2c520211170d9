<?xml version="1.0" encoding="utf-8"?>
<!--
  KUKA LBR iiwa 14 R820, a second 7-DOF arm for robus (the default is the Franka Panda).

  Written for robus from the arm's published data-sheet values; it is not derived from, and
  does not reproduce, any vendor or ROS description file:
    - axes A1..A7 alternate about the arm's long axis and across it (z, y, z, -y, z, y, z at
      q = 0, where the arm stands straight up);
    - base to A2 0.360 m, A2 to A4 0.420 m, A4 to A6 0.400 m, A6 to the flange 0.126 m;
    - position limits +-170, +-120, +-170, +-120, +-170, +-120, +-175 deg;
    - velocity limits 85, 85, 100, 75, 130, 135, 135 deg/s;
    - maximum torques 320, 320, 176, 176, 110, 40, 40 N m.
  Masses are a plausible split of the data sheet's ~30 kg; inertias are approximations (each
  link a uniform solid cylinder along its long axis, with the centre of mass near the middle of
  the segment), not measured values. Good enough for the simulated bench; a real arm's model
  should come from its own identified dynamics.

  Frames: every link frame is parallel to the base frame at q = 0 and sits on its joint's axis;
  A1, A3, A5, A7 turn about z, A2 and A6 about +y, A4 about -y (a positive A2 and a
  negative A4 both bend the arm forward, toward +x).

  The tree has two leaf links, as the descriptions of real arms often do: the flange
  (iiwa_link_ee) and a bracket for a tracking marker on link 7 (iiwa_marker_bracket). A scan
  configuration must therefore name the flange: "tip_link": "iiwa_link_ee"
  (examples/scan-config-iiwa14.json).
-->
<robot name="iiwa14">
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.012 0 0.07" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0294" ixy="0" ixz="0" iyy="0.0294" iyz="0" izz="0.0363"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.11" length="0.15"/>
      </geometry>
    </visual>
  </link>

  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="1.4835" effort="320"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.015 0.11" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0245" ixy="0" ixz="0" iyy="0.0245" iyz="0" izz="0.01225"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.105" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.21"/>
      </geometry>
    </visual>
  </link>

  <!-- A2: 0.15 + 0.21 = 0.36 m above the base. -->
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.21" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.4835" effort="320"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.015 0.09" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0228" ixy="0" ixz="0" iyy="0.0228" iyz="0" izz="0.01225"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.07" length="0.2"/>
      </geometry>
    </visual>
  </link>

  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="1.7453" effort="176"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.015 0.13" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0204" ixy="0" ixz="0" iyy="0.0204" iyz="0" izz="0.00845"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.065" length="0.22"/>
      </geometry>
    </visual>
  </link>

  <!-- A4: 0.20 + 0.22 = 0.42 m beyond A2. -->
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.22" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.309" effort="176"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 -0.015 0.08" rpy="0 0 0"/>
      <mass value="3.8"/>
      <inertia ixx="0.0167" ixy="0" ixz="0" iyy="0.0167" iyz="0" izz="0.00803"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.065" length="0.2"/>
      </geometry>
    </visual>
  </link>

  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9671" upper="2.9671" velocity="2.2689" effort="110"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 0.01 0.11" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.0106" ixy="0" ixz="0" iyy="0.0106" iyz="0" izz="0.00393"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.2"/>
      </geometry>
    </visual>
  </link>

  <!-- A6: 0.20 + 0.20 = 0.40 m beyond A4. -->
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="2.3562" effort="40"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 -0.005 0.02" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.00413" ixy="0" ixz="0" iyy="0.00413" iyz="0" izz="0.00393"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.055" length="0.1"/>
      </geometry>
    </visual>
  </link>

  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543" upper="3.0543" velocity="2.3562" effort="40"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00052" ixy="0" ixz="0" iyy="0.00052" iyz="0" izz="0.00061"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.033" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.045" length="0.066"/>
      </geometry>
    </visual>
  </link>

  <!-- The flange: 0.06 + 0.066 = 0.126 m beyond A6, z out of the flange face. -->
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.066" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_link_ee"/>

  <!-- A bracket for a tracking marker on the side of link 7: the tree's second leaf. -->
  <joint name="iiwa_marker_bracket_joint" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_marker_bracket"/>
    <origin xyz="0.05 0 0.03" rpy="0 1.5708 0"/>
  </joint>
  <link name="iiwa_marker_bracket">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.00006" ixy="0" ixz="0" iyy="0.00006" iyz="0" izz="0.00003"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry>
        <box size="0.02 0.02 0.06"/>
      </geometry>
    </visual>
  </link>
</robot>
