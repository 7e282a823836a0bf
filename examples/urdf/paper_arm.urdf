<?xml version="1.0"?>
<!-- The paper's double pendulum (Table III) as URDF: 0.34 m links, 5.0 / 4.6 kg, centres of mass mid-link,
     0.0453 / 0.0492 kg m^2 about them (about the joint axis, y). q = 0 hangs along -z; gravity is -z.
     `bistiff run paper_arm.toml` reads it with robot.urdf = "paper_arm.urdf", robot.tcp_frame = "tcp". -->
<robot name="bsa_paper_arm">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.0453" ixy="0" ixz="0" iyy="0.0453" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0 0 -0.34" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="100" velocity="10"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.17" rpy="0 0 0"/>
      <mass value="4.6"/>
      <inertia ixx="0.0492" ixy="0" ixz="0" iyy="0.0492" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tcp"/>
    <origin xyz="0 0 -0.34" rpy="0 0 0"/>
  </joint>
  <link name="tcp"/>
</robot>
