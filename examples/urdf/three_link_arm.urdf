<?xml version="1.0"?>
<!-- A three-link arm: links of 0.30 / 0.25 / 0.20 m, 3.0 / 2.0 / 1.0 kg, centres of mass off mid-link;
     joints about +x (j2, j3 written as -y in a link frame turned by 90 degrees about z), an offset of j2 along
     the axis (ignored by the planar model), a tilted inertial frame on l2, the TCP on a fixed joint.
     q = 0 hangs along -z; gravity is -z. -->
<robot name="three_link_arm">
  <link name="world_base"/>
  <joint name="j1" type="continuous">
    <parent link="world_base"/>
    <child link="l1"/>
    <origin xyz="0.1 0.2 1.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.05 0 -0.30" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="10"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0.3 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0 0 -0.25" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="10"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="tool" type="fixed">
    <parent link="l3"/>
    <child link="tcp"/>
    <origin xyz="0 0 -0.20" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
</robot>
