<?xml version="1.0"?>
<!-- A Franka-style parallel-jaw gripper. Kinematics as published in franka_description
     (github.com/frankarobotics/franka_description, end_effectors/common/franka_hand.xacro):
     the finger joints at z = 0.0584 m above the hand frame, the right finger turned by pi
     about z, both prismatic along their own y from 0 to 0.04 m, the right finger mimicking
     the left; the rubber finger tips' collision boxes (17.5 x 15.2 x 18.5 mm at
     (0, 7.58, 45.25) mm in the finger frame) as there, so each finger's inner face is the
     plane y = 0 of its frame. The finger tip link of each finger is the centre of that
     face; the hand body is the self-collision capsule of franka_description (radius
     0.04 m, 0.1 m long along y, at z = 0.04 m). Meshes and inertias are left out. -->
<robot name="parallel_jaw">
  <link name="hand">
    <collision><origin xyz="0 0 0.04" rpy="1.5707963267948966 0 0"/><geometry><capsule radius="0.04" length="0.1"/></geometry></collision>
  </link>
  <link name="leftfinger">
    <collision><origin xyz="0 0.00758 0.04525"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>
  <link name="rightfinger">
    <collision><origin xyz="0 0.00758 0.04525"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>
  <link name="leftfinger_tip"/>
  <link name="rightfinger_tip"/>
  <joint name="finger_joint1" type="prismatic">
    <parent link="hand"/><child link="leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
  </joint>
  <joint name="finger_joint2" type="prismatic">
    <parent link="hand"/><child link="rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
    <mimic joint="finger_joint1"/>
  </joint>
  <joint name="leftfinger_tip_joint" type="fixed">
    <parent link="leftfinger"/><child link="leftfinger_tip"/>
    <origin xyz="0 0 0.04525"/>
  </joint>
  <joint name="rightfinger_tip_joint" type="fixed">
    <parent link="rightfinger"/><child link="rightfinger_tip"/>
    <origin xyz="0 0 0.04525"/>
  </joint>
</robot>
