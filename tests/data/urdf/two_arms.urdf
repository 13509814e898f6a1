<?xml version="1.0"?>
<!-- Hand-written for erik's tests (tests/test_urdf.py): a torso with two arms, so the
     chain must be chosen with the root and tip options; a camera frame hangs from the torso by a
     fixed joint only (no branch of its own); the left gripper has a prismatic finger
     (refused only on a chain through it). Metres and radians. -->
<robot name="two_arms">
  <link name="base"/>
  <link name="torso"/>
  <link name="camera"/>
  <link name="l_shoulder"/>
  <link name="l_arm"/>
  <link name="l_hand"/>
  <link name="l_finger"/>
  <link name="r_shoulder"/>
  <link name="r_arm"/>
  <link name="r_hand"/>

  <joint name="waist" type="continuous">
    <origin xyz="0 0 0.4" rpy="0 0 0.1"/>
    <parent link="base"/>
    <child link="torso"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="camera_mount" type="fixed">
    <origin xyz="0.1 0 0.3" rpy="0 0.4 0"/>
    <parent link="torso"/>
    <child link="camera"/>
  </joint>
  <joint name="l_pitch" type="revolute">
    <origin xyz="0 0.2 0.25" rpy="-0.3 0 0"/>
    <parent link="torso"/>
    <child link="l_shoulder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="2.0" effort="1" velocity="1"/>
  </joint>
  <joint name="l_yaw" type="revolute">
    <origin xyz="0 0.05 0" rpy="0 0 0.2"/>
    <parent link="l_shoulder"/>
    <child link="l_arm"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="l_arm"/>
    <child link="l_hand"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="0.0" effort="1" velocity="1"/>
  </joint>
  <joint name="l_grip" type="prismatic">
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <parent link="l_hand"/>
    <child link="l_finger"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="1" velocity="1"/>
  </joint>
  <joint name="r_pitch" type="revolute">
    <origin xyz="0 -0.2 0.25" rpy="0.3 0 0"/>
    <parent link="torso"/>
    <child link="r_shoulder"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0" upper="2.0" effort="1" velocity="1"/>
  </joint>
  <joint name="r_yaw" type="revolute">
    <origin xyz="0 -0.05 0" rpy="0 0 -0.2"/>
    <parent link="r_shoulder"/>
    <child link="r_arm"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.5" upper="0.5" effort="1" velocity="1"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <parent link="r_arm"/>
    <child link="r_hand"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="0.0" effort="1" velocity="1"/>
  </joint>
</robot>
