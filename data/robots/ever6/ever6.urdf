<?xml version="1.0"?>
<!-- EveR6-like dual-arm social robot for sysid. Geometry, masses and inertias are assumptions
     documented in README.md beside this file; the joint ranges of joints 1, 2 and 4 are the
     paper's Table 1. Generated once, then maintained by hand. -->
<robot name="ever6">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.15" ixy="0" ixz="0" iyy="0.12" iyz="0" izz="0.08"/>
    </inertial>
  </link>
  <joint name="r_joint1" type="revolute">
    <parent link="torso"/>
    <child link="r_link1"/>
    <origin xyz="0 -0.175 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.523599" upper="1.396263" effort="30.2" velocity="4.29"/>
  </joint>
  <link name="r_link1">
    <inertial>
      <origin xyz="0 -0.025 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000403125" ixy="0" ixz="0" iyy="0.000403125" iyz="0" izz="0.00050625"/>
    </inertial>
  </link>
  <joint name="r_joint2" type="revolute">
    <parent link="r_link1"/>
    <child link="r_link2"/>
    <origin xyz="0 -0.04 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.000000" upper="1.919862" effort="30.2" velocity="4.29"/>
  </joint>
  <link name="r_link2">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000493333" ixy="0" ixz="0" iyy="0.000493333" iyz="0" izz="0.00032"/>
    </inertial>
  </link>
  <joint name="r_joint3" type="revolute">
    <parent link="r_link2"/>
    <child link="r_link3"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.570796" upper="1.570796" effort="14.6" velocity="6.61"/>
  </joint>
  <link name="r_link3">
    <inertial>
      <origin xyz="0.002 0 -0.09" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00373333" ixy="0" ixz="0" iyy="0.00373333" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <joint name="r_joint4" type="revolute">
    <parent link="r_link3"/>
    <child link="r_link4"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="14.6" velocity="6.61"/>
  </joint>
  <link name="r_link4">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000205833" ixy="0" ixz="0" iyy="0.000205833" iyz="0" izz="0.000245"/>
    </inertial>
  </link>
  <joint name="r_joint5" type="revolute">
    <parent link="r_link4"/>
    <child link="r_link5"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.570796" upper="1.570796" effort="2.2" velocity="13.3"/>
  </joint>
  <link name="r_link5">
    <inertial>
      <origin xyz="0 0.002 -0.09" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00179467" ixy="0" ixz="0" iyy="0.00179467" iyz="0" izz="0.000256"/>
    </inertial>
  </link>
  <joint name="r_joint6" type="revolute">
    <parent link="r_link5"/>
    <child link="r_link6"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.047198" upper="1.047198" effort="2.2" velocity="13.3"/>
  </joint>
  <link name="r_link6">
    <inertial>
      <origin xyz="0.01 0 -0.065" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00063" ixy="0" ixz="0" iyy="0.00063" iyz="0" izz="0.000135"/>
    </inertial>
  </link>
  <joint name="r_hand_joint" type="fixed">
    <parent link="r_link6"/>
    <child link="r_hand"/>
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
  </joint>
  <link name="r_hand"/>
  <joint name="l_joint1" type="revolute">
    <parent link="torso"/>
    <child link="l_link1"/>
    <origin xyz="0 0.175 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.523599" upper="1.396263" effort="30.2" velocity="4.29"/>
  </joint>
  <link name="l_link1">
    <inertial>
      <origin xyz="0 0.025 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000403125" ixy="0" ixz="0" iyy="0.000403125" iyz="0" izz="0.00050625"/>
    </inertial>
  </link>
  <joint name="l_joint2" type="revolute">
    <parent link="l_link1"/>
    <child link="l_link2"/>
    <origin xyz="0 0.04 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.000000" upper="1.919862" effort="30.2" velocity="4.29"/>
  </joint>
  <link name="l_link2">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000493333" ixy="0" ixz="0" iyy="0.000493333" iyz="0" izz="0.00032"/>
    </inertial>
  </link>
  <joint name="l_joint3" type="revolute">
    <parent link="l_link2"/>
    <child link="l_link3"/>
    <origin xyz="0 0 -0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="14.6" velocity="6.61"/>
  </joint>
  <link name="l_link3">
    <inertial>
      <origin xyz="0.002 0 -0.09" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00373333" ixy="0" ixz="0" iyy="0.00373333" iyz="0" izz="0.0008"/>
    </inertial>
  </link>
  <joint name="l_joint4" type="revolute">
    <parent link="l_link3"/>
    <child link="l_link4"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.000000" upper="1.919862" effort="14.6" velocity="6.61"/>
  </joint>
  <link name="l_link4">
    <inertial>
      <origin xyz="0 0 -0.025" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000205833" ixy="0" ixz="0" iyy="0.000205833" iyz="0" izz="0.000245"/>
    </inertial>
  </link>
  <joint name="l_joint5" type="revolute">
    <parent link="l_link4"/>
    <child link="l_link5"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.570796" upper="1.570796" effort="2.2" velocity="13.3"/>
  </joint>
  <link name="l_link5">
    <inertial>
      <origin xyz="0 -0.002 -0.09" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00179467" ixy="0" ixz="0" iyy="0.00179467" iyz="0" izz="0.000256"/>
    </inertial>
  </link>
  <joint name="l_joint6" type="revolute">
    <parent link="l_link5"/>
    <child link="l_link6"/>
    <origin xyz="0 0 -0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.047198" upper="1.047198" effort="2.2" velocity="13.3"/>
  </joint>
  <link name="l_link6">
    <inertial>
      <origin xyz="0.01 0 -0.065" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00063" ixy="0" ixz="0" iyy="0.00063" iyz="0" izz="0.000135"/>
    </inertial>
  </link>
  <joint name="l_hand_joint" type="fixed">
    <parent link="l_link6"/>
    <child link="l_hand"/>
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
  </joint>
  <link name="l_hand"/>
</robot>
