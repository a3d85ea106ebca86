<?xml version="1.0"?>
<robot name="ever6">
  <!-- identified by sysid from ever6; armature, torque offset and the Coulomb smoothing (eps = 0.05 rad/s) are in params.json --><link name="torso">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0" />
      <mass value="8.0" />
      <inertia ixx="0.15" ixy="0" ixz="0" iyy="0.12" iyz="0" izz="0.08" />
    </inertial>
  </link>
  <joint name="r_joint1" type="revolute">
    <parent link="torso" />
    <child link="r_link1" />
    <origin xyz="0 -0.175 0.4" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.523599" upper="1.396263" effort="30.2" velocity="4.29" />
  <dynamics damping="1.023088823648473" friction="0.718983145335064" /></joint>
  <link name="r_link1">
    <inertial><origin xyz="-0.001377313016095862 -0.02500000000000001 0.0007612572535028265" rpy="0 0 0" /><mass value="0.4999999999999999" /><inertia ixx="0.0004028352436969948" ixy="1.7216412701198278e-05" ixz="-5.242447619234153e-07" iyy="0.00034135138098492145" iyz="-9.515715668785335e-06" izz="0.0005053015044278466" /></inertial></link>
  <joint name="r_joint2" type="revolute">
    <parent link="r_link1" />
    <child link="r_link2" />
    <origin xyz="0 -0.04 0" rpy="0 0 0" />
    <axis xyz="-1 0 0" />
    <limit lower="0.000000" upper="1.919862" effort="30.2" velocity="4.29" />
  <dynamics damping="0.852573237389001" friction="1.0032584820504875" /></joint>
  <link name="r_link2">
    <inertial><origin xyz="0.0014019696294648102 0.006693675525844623 -0.13450360843126122" rpy="0 0 0" /><mass value="1.4106951640446743" /><inertia ixx="0.020576558056801517" ixy="-0.000634995141940522" ixz="0.0008041856595097613" iyy="0.010071755497102527" iyz="0.005325556276351832" izz="0.010645175717396036" /></inertial></link>
  <joint name="r_joint3" type="fixed">
    <parent link="r_link2" />
    <child link="r_link3" />
    <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="r_link3">
    </link>
  <joint name="r_joint4" type="revolute">
    <parent link="r_link3" />
    <child link="r_link4" />
    <origin xyz="0 0 -0.2" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="0.000000" upper="1.919862" effort="14.6" velocity="6.61" />
  <dynamics damping="0.4242325568909805" friction="0.5596889239800386" /></joint>
  <link name="r_link4">
    <inertial><origin xyz="0.0029885169379362596 -0.008456277302159622 -0.14734695554953134" rpy="0 0 0" /><mass value="1.0934970021682753" /><inertia ixx="0.00981028623946956" ixy="-0.0010124528434809006" ixz="0.0064281504013886746" iyy="0.017930670941146497" iyz="-0.0022924885624346757" izz="0.013323440365529123" /></inertial></link>
  <joint name="r_joint5" type="fixed">
    <parent link="r_link4" />
    <child link="r_link5" />
    <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="r_link5">
    </link>
  <joint name="r_joint6" type="fixed">
    <parent link="r_link5" />
    <child link="r_link6" />
    <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="r_link6">
    </link>
  <joint name="r_hand_joint" type="fixed">
    <parent link="r_link6" />
    <child link="r_hand" />
    <origin xyz="0 0 -0.15" rpy="0 0 0" />
  </joint>
  <link name="r_hand" />
  <joint name="l_joint1" type="revolute">
    <parent link="torso" />
    <child link="l_link1" />
    <origin xyz="0 0.175 0.4" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.523599" upper="1.396263" effort="30.2" velocity="4.29" />
  <dynamics damping="0.8177074292073476" friction="0.9655380571604224" /></joint>
  <link name="l_link1">
    <inertial><origin xyz="0.0003090857266894439 0.025000000000000005 -0.0004917529617987129" rpy="0 0 0" /><mass value="0.5000000000000001" /><inertia ixx="0.00040300408951228115" ixy="3.863571583618031e-06" ixz="-7.599691077461915e-08" iyy="0.00040853696920135674" iyz="-6.146912022483915e-06" izz="0.0005062022330067785" /></inertial></link>
  <joint name="l_joint2" type="revolute">
    <parent link="l_link1" />
    <child link="l_link2" />
    <origin xyz="0 0.04 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="0.000000" upper="1.919862" effort="30.2" velocity="4.29" />
  <dynamics damping="0.8839694482973006" friction="0.8598000334494118" /></joint>
  <link name="l_link2">
    <inertial><origin xyz="0.001445904177615986 0.006441121974372739 -0.1343070089842724" rpy="0 0 0" /><mass value="1.4139913417717151" /><inertia ixx="0.015597386480507503" ixy="0.006307089378404842" ixz="-0.00588968305064803" iyy="0.01849965204084499" iyz="0.0029465530318743627" izz="0.013461579075032318" /></inertial></link>
  <joint name="l_joint3" type="fixed">
    <parent link="l_link2" />
    <child link="l_link3" />
    <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="l_link3">
    </link>
  <joint name="l_joint4" type="revolute">
    <parent link="l_link3" />
    <child link="l_link4" />
    <origin xyz="0 0 -0.2" rpy="0 0 0" />
    <axis xyz="0 -1 0" />
    <limit lower="0.000000" upper="1.919862" effort="14.6" velocity="6.61" />
  <dynamics damping="0.5273022154562634" friction="0.44328172879765376" /></joint>
  <link name="l_link4">
    <inertial><origin xyz="0.0021726450310293063 -0.007237921074943405 -0.14021278951915445" rpy="0 0 0" /><mass value="1.4031309974976924" /><inertia ixx="0.01909488361004678" ixy="-0.003286419607751794" ixz="-0.008704044564960278" iyy="0.01989379839347227" iyz="-0.006565773342582389" izz="0.010341021203383673" /></inertial></link>
  <joint name="l_joint5" type="fixed">
    <parent link="l_link4" />
    <child link="l_link5" />
    <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="l_link5">
    </link>
  <joint name="l_joint6" type="fixed">
    <parent link="l_link5" />
    <child link="l_link6" />
    <origin xyz="0.0 0.0 -0.2" rpy="0.0 0.0 0.0" />
    </joint>
  <link name="l_link6">
    </link>
  <joint name="l_hand_joint" type="fixed">
    <parent link="l_link6" />
    <child link="l_hand" />
    <origin xyz="0 0 -0.15" rpy="0 0 0" />
  </joint>
  <link name="l_hand" />
</robot>
