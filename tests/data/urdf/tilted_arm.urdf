<?xml version="1.0"?>
<!-- Hand-written for erik's tests (tests/test_urdf.py): tilted axes, rpy origins, fixed
     joints before, between and after the moving joints, a continuous joint, asymmetric
     limits, an unnormalised axis, a joint without <origin> and one without <axis>
     (URDF's default +X). Metres and radians. -->
<robot name="tilted_arm">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <link name="world"/>
  <link name="base_link">
    <visual><geometry><box size="0.2 0.2 0.1"/></geometry><material name="grey"/></visual>
  </link>
  <link name="shoulder"/>
  <link name="upper_arm"/>
  <link name="elbow_bracket"/>
  <link name="elbow_plate"/>
  <link name="forearm"/>
  <link name="wrist"/>
  <link name="hand"/>
  <link name="flange"/>
  <link name="tool"/>

  <joint name="world_to_base" type="fixed">
    <origin xyz="0.5 -0.2 0.1" rpy="0 0 0.7"/>
    <parent link="world"/>
    <child link="base_link"/>
  </joint>
  <joint name="pan" type="revolute">
    <origin xyz="0 0 0.15" rpy="0.1 -0.2 0.3"/>
    <parent link="base_link"/>
    <child link="shoulder"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="1.2" effort="10" velocity="1"/>
  </joint>
  <joint name="lift" type="revolute">
    <origin xyz="0.03 0.01 0.12" rpy="1.5707963267948966 0 0.25"/>
    <parent link="shoulder"/>
    <child link="upper_arm"/>
    <axis xyz="0.3 0.5 0.8"/>
    <limit lower="-0.4" upper="2.1" effort="10" velocity="1"/>
  </joint>
  <joint name="bracket_a" type="fixed">
    <origin xyz="0.25 0 0.02" rpy="0 0.3 0"/>
    <parent link="upper_arm"/>
    <child link="elbow_bracket"/>
  </joint>
  <joint name="bracket_b" type="fixed">
    <origin xyz="0 0.04 0" rpy="-0.2 0 0.9"/>
    <parent link="elbow_bracket"/>
    <child link="elbow_plate"/>
  </joint>
  <joint name="elbow" type="revolute">
    <origin xyz="0.01 0 0.05" rpy="0.4 0.5 -0.6"/>
    <parent link="elbow_plate"/>
    <child link="forearm"/>
    <axis xyz="0 2 0"/>
    <limit lower="-1.9" upper="0.3" effort="10" velocity="1"/>
  </joint>
  <joint name="roll" type="continuous">
    <origin xyz="0.2 0 0" rpy="0 0 0"/>
    <parent link="forearm"/>
    <child link="wrist"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="flex" type="revolute">
    <parent link="wrist"/>
    <child link="hand"/>
    <limit lower="-0.7" upper="1.6" effort="10" velocity="1"/>
  </joint>
  <joint name="hand_to_flange" type="fixed">
    <origin xyz="0.06 0.01 -0.02" rpy="0 1.5707963267948966 0"/>
    <parent link="hand"/>
    <child link="flange"/>
  </joint>
  <joint name="flange_to_tool" type="fixed">
    <origin xyz="0 0 0.1" rpy="0.2 0 0.5"/>
    <parent link="flange"/>
    <child link="tool"/>
  </joint>
</robot>
