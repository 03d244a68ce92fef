<?xml version="1.0"?>
<!-- KUKA LWR 4+ (V-REP "LBR4p" joint convention) with a square aluminium pad on the flange.
     Kinematics, limits and inertias: see README.md ("Robot model"); pad: 0.20 m side, 0.01 m
     aluminium (2700 kg/m^3). The pad frame sits on the centre of the pad's contact face, 0.02 m
     out along the flange z axis, turned 180 deg about it; its z axis is the outward face normal.
     A scenario may change the pad side: the code rescales the pad mass and inertia (same density
     and thickness) for both the plant and the controller model. -->
<robot name="kuka_lwr4p">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.0002 -0.0257 0.1201" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0163" ixy="0" ixz="0" iyy="0.0162" iyz="0.0035" izz="0.005"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0.0277 0.0888" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0163" ixy="0" ixz="0" iyy="0.0162" iyz="0.0035" izz="0.005"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="-0.0001 0.0277 0.1196" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0163" ixy="0" ixz="0" iyy="0.0162" iyz="-0.0035" izz="0.005"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 -0.0257 0.0889" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0163" ixy="0" ixz="0" iyy="0.0162" iyz="-0.0035" izz="0.005"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 -0.0254 0.0944" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.0091" iyz="0.0031" izz="0.0037"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0.0002 0.0088 0.0047" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0.0" izz="0.0034"/>
    </inertial>
  </link>
  <link name="link7">
    <inertial>
      <origin xyz="0 -0.0005 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0001017" ixy="0" ixz="0" iyy="0.0001017" iyz="0.0" izz="0.0001584"/>
    </inertial>
  </link>
  <link name="pad">
    <inertial>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="1.08"/>
      <inertia ixx="0.003609" ixy="0" ixz="0" iyy="0.003609" iyz="0" izz="0.0072"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><box size="0.2 0.2 0.01"/></geometry>
    </collision>
  </link>
  <joint name="A1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="1.9198621772" effort="176"/>
  </joint>
  <joint name="A2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2005" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="1.9198621772" effort="176"/>
  </joint>
  <joint name="A3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="2.2340214426" effort="100"/>
  </joint>
  <joint name="A4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="2.2340214426" effort="100"/>
  </joint>
  <joint name="A5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="3.5604716741" effort="100"/>
  </joint>
  <joint name="A6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="3.2114058237" effort="38"/>
  </joint>
  <joint name="A7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="3.2114058237" effort="38"/>
  </joint>
  <joint name="pad_mount" type="fixed">
    <parent link="link7"/>
    <child link="pad"/>
    <origin xyz="0 0 0.02" rpy="0 0 3.141592653589793"/>
  </joint>
</robot>
