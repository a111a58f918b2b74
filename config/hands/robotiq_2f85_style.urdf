<?xml version="1.0"?>
<!-- A Robotiq 2F-85-style four-bar gripper. Joint origins, axes, limits and mimic couplings
     as published in ros2_robotiq_gripper (github.com/PickNikRobotics/ros2_robotiq_gripper,
     robotiq_description/urdf/robotiq_2f_85_macro.urdf.xacro): each finger is the outer
     knuckle (revolute, driven; the right one mimics the left with multiplier -1) and the
     finger tip (the parallel link of the four-bar, mimicking the left knuckle with the
     opposite sign of its own knuckle), so the pads stay parallel while the finger closes.
     The inner knuckles close the four-bar loop and carry no contact: they are side branches
     here. The finger tip links' pad point is each link's published centre of mass. Meshes
     and inertias are left out; the base is a box of the body's size. -->
<robot name="robotiq_2f85_style">
  <link name="robotiq_85_base_link">
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.085 0.04 0.06"/></geometry></collision>
  </link>
  <link name="robotiq_85_left_knuckle_link"/>
  <link name="robotiq_85_right_knuckle_link"/>
  <link name="robotiq_85_left_finger_link"/>
  <link name="robotiq_85_right_finger_link"/>
  <link name="robotiq_85_left_inner_knuckle_link"/>
  <link name="robotiq_85_right_inner_knuckle_link"/>
  <link name="robotiq_85_left_finger_tip_link"/>
  <link name="robotiq_85_right_finger_tip_link"/>
  <joint name="robotiq_85_left_knuckle_joint" type="revolute">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_left_knuckle_link"/>
    <axis xyz="0 -1 0"/><origin xyz="0.03060114 0.0 0.05490452" rpy="0 0 0"/>
    <limit lower="0.0" upper="0.8" velocity="0.5" effort="50"/>
  </joint>
  <joint name="robotiq_85_right_knuckle_joint" type="revolute">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_right_knuckle_link"/>
    <axis xyz="0 -1 0"/><origin xyz="-0.03060114 0.0 0.05490452" rpy="0 0 0"/>
    <limit lower="-0.8" upper="0.0" velocity="0.5" effort="50"/>
    <mimic joint="robotiq_85_left_knuckle_joint" multiplier="-1"/>
  </joint>
  <joint name="robotiq_85_left_finger_joint" type="fixed">
    <parent link="robotiq_85_left_knuckle_link"/><child link="robotiq_85_left_finger_link"/>
    <origin xyz="0.03152616 0.0 -0.00376347" rpy="0 0 0"/>
  </joint>
  <joint name="robotiq_85_right_finger_joint" type="fixed">
    <parent link="robotiq_85_right_knuckle_link"/><child link="robotiq_85_right_finger_link"/>
    <origin xyz="-0.03152616 0.0 -0.00376347" rpy="0 0 0"/>
  </joint>
  <joint name="robotiq_85_left_inner_knuckle_joint" type="continuous">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_left_inner_knuckle_link"/>
    <axis xyz="0 -1 0"/><origin xyz="0.0127 0.0 0.06142" rpy="0 0 0"/>
    <mimic joint="robotiq_85_left_knuckle_joint"/>
  </joint>
  <joint name="robotiq_85_right_inner_knuckle_joint" type="continuous">
    <parent link="robotiq_85_base_link"/><child link="robotiq_85_right_inner_knuckle_link"/>
    <axis xyz="0 -1 0"/><origin xyz="-0.0127 0.0 0.06142" rpy="0 0 0"/>
    <mimic joint="robotiq_85_left_knuckle_joint" multiplier="-1"/>
  </joint>
  <joint name="robotiq_85_left_finger_tip_joint" type="continuous">
    <parent link="robotiq_85_left_finger_link"/><child link="robotiq_85_left_finger_tip_link"/>
    <axis xyz="0 -1 0"/><origin xyz="0.00563134 0.0 0.04718515" rpy="0 0 0"/>
    <mimic joint="robotiq_85_left_knuckle_joint" multiplier="-1"/>
  </joint>
  <joint name="robotiq_85_right_finger_tip_joint" type="continuous">
    <parent link="robotiq_85_right_finger_link"/><child link="robotiq_85_right_finger_tip_link"/>
    <axis xyz="0 -1 0"/><origin xyz="-0.00563134 0.0 0.04718515" rpy="0 0 0"/>
    <mimic joint="robotiq_85_left_knuckle_joint"/>
  </joint>
</robot>
