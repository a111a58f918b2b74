<?xml version="1.0"?>
<!-- An Allegro-style four-finger hand, 16 revolute joints (right hand). Joint origins, axes
     and limits as published by SimLab/Wonik Robotics in allegro_hand_ros
     (github.com/simlabrobotics/allegro_hand_ros,
     allegro_hand_description/allegro_hand_description_right.urdf), with its collision boxes
     and fingertip spheres; meshes and inertias are left out. The finger tip links are the
     centres of the 12 mm fingertip spheres. -->
<robot name="allegro_style">
  <link name="base_link">
    <collision><origin xyz="-0.0093 0 -0.0475"/><geometry><box size="0.0408 0.113 0.095"/></geometry></collision>
  </link>
  <link name="link_0.0"><collision><origin xyz="0 0 0.0082"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision></link>
  <joint name="joint_0.0" type="revolute"><parent link="base_link"/><child link="link_0.0"/>
    <origin xyz="0 0.0435 -0.001542" rpy="-0.08726646255 0 0"/><axis xyz="0 0 1"/><limit effort="0" lower="-0.47" upper="0.47" velocity="0"/></joint>
  <link name="link_1.0"><collision><origin xyz="0 0 0.027"/><geometry><box size="0.0196 0.0275 0.054"/></geometry></collision></link>
  <joint name="joint_1.0" type="revolute"><parent link="link_0.0"/><child link="link_1.0"/>
    <origin xyz="0 0 0.0164"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.196" upper="1.61" velocity="0"/></joint>
  <link name="link_2.0"><collision><origin xyz="0 0 0.0192"/><geometry><box size="0.0196 0.0275 0.0384"/></geometry></collision></link>
  <joint name="joint_2.0" type="revolute"><parent link="link_1.0"/><child link="link_2.0"/>
    <origin xyz="0 0 0.054"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.174" upper="1.709" velocity="0"/></joint>
  <link name="link_3.0"><collision><origin xyz="0 0 0.01335"/><geometry><box size="0.0196 0.0275 0.0267"/></geometry></collision></link>
  <joint name="joint_3.0" type="revolute"><parent link="link_2.0"/><child link="link_3.0"/>
    <origin xyz="0 0 0.0384"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.227" upper="1.618" velocity="0"/></joint>
  <link name="link_3.0_tip"><collision><geometry><sphere radius="0.012"/></geometry></collision></link>
  <joint name="joint_3.0_tip" type="fixed"><parent link="link_3.0"/><child link="link_3.0_tip"/><origin xyz="0 0 0.0267"/></joint>
  <link name="link_4.0"><collision><origin xyz="0 0 0.0082"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision></link>
  <joint name="joint_4.0" type="revolute"><parent link="base_link"/><child link="link_4.0"/>
    <origin xyz="0 0 0.0007" rpy="0 0 0"/><axis xyz="0 0 1"/><limit effort="0" lower="-0.47" upper="0.47" velocity="0"/></joint>
  <link name="link_5.0"><collision><origin xyz="0 0 0.027"/><geometry><box size="0.0196 0.0275 0.054"/></geometry></collision></link>
  <joint name="joint_5.0" type="revolute"><parent link="link_4.0"/><child link="link_5.0"/>
    <origin xyz="0 0 0.0164"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.196" upper="1.61" velocity="0"/></joint>
  <link name="link_6.0"><collision><origin xyz="0 0 0.0192"/><geometry><box size="0.0196 0.0275 0.0384"/></geometry></collision></link>
  <joint name="joint_6.0" type="revolute"><parent link="link_5.0"/><child link="link_6.0"/>
    <origin xyz="0 0 0.054"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.174" upper="1.709" velocity="0"/></joint>
  <link name="link_7.0"><collision><origin xyz="0 0 0.01335"/><geometry><box size="0.0196 0.0275 0.0267"/></geometry></collision></link>
  <joint name="joint_7.0" type="revolute"><parent link="link_6.0"/><child link="link_7.0"/>
    <origin xyz="0 0 0.0384"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.227" upper="1.618" velocity="0"/></joint>
  <link name="link_7.0_tip"><collision><geometry><sphere radius="0.012"/></geometry></collision></link>
  <joint name="joint_7.0_tip" type="fixed"><parent link="link_7.0"/><child link="link_7.0_tip"/><origin xyz="0 0 0.0267"/></joint>
  <link name="link_8.0"><collision><origin xyz="0 0 0.0082"/><geometry><box size="0.0196 0.0275 0.0164"/></geometry></collision></link>
  <joint name="joint_8.0" type="revolute"><parent link="base_link"/><child link="link_8.0"/>
    <origin xyz="0 -0.0435 -0.001542" rpy="0.08726646255 0 0"/><axis xyz="0 0 1"/><limit effort="0" lower="-0.47" upper="0.47" velocity="0"/></joint>
  <link name="link_9.0"><collision><origin xyz="0 0 0.027"/><geometry><box size="0.0196 0.0275 0.054"/></geometry></collision></link>
  <joint name="joint_9.0" type="revolute"><parent link="link_8.0"/><child link="link_9.0"/>
    <origin xyz="0 0 0.0164"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.196" upper="1.61" velocity="0"/></joint>
  <link name="link_10.0"><collision><origin xyz="0 0 0.0192"/><geometry><box size="0.0196 0.0275 0.0384"/></geometry></collision></link>
  <joint name="joint_10.0" type="revolute"><parent link="link_9.0"/><child link="link_10.0"/>
    <origin xyz="0 0 0.054"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.174" upper="1.709" velocity="0"/></joint>
  <link name="link_11.0"><collision><origin xyz="0 0 0.01335"/><geometry><box size="0.0196 0.0275 0.0267"/></geometry></collision></link>
  <joint name="joint_11.0" type="revolute"><parent link="link_10.0"/><child link="link_11.0"/>
    <origin xyz="0 0 0.0384"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.227" upper="1.618" velocity="0"/></joint>
  <link name="link_11.0_tip"><collision><geometry><sphere radius="0.012"/></geometry></collision></link>
  <joint name="joint_11.0_tip" type="fixed"><parent link="link_11.0"/><child link="link_11.0_tip"/><origin xyz="0 0 0.0267"/></joint>
  <link name="link_12.0"><collision><origin xyz="0.0091 -0.009 0.0145"/><geometry><box size="0.0358 0.034 0.0455"/></geometry></collision></link>
  <joint name="joint_12.0" type="revolute"><parent link="base_link"/><child link="link_12.0"/>
    <origin xyz="-0.0182 0.019333 -0.045987" rpy="0 -1.65806278845 -1.5707963259"/><axis xyz="-1 0 0"/><limit effort="0" lower="0.263" upper="1.396" velocity="0"/></joint>
  <link name="link_13.0"><collision><origin xyz="0 0 0.00885"/><geometry><box size="0.0196 0.0275 0.0177"/></geometry></collision></link>
  <joint name="joint_13.0" type="revolute"><parent link="link_12.0"/><child link="link_13.0"/>
    <origin xyz="-0.027 0.005 0.0399"/><axis xyz="0 0 1"/><limit effort="0" lower="-0.105" upper="1.163" velocity="0"/></joint>
  <link name="link_14.0"><collision><origin xyz="0 0 0.0257"/><geometry><box size="0.0196 0.0275 0.0514"/></geometry></collision></link>
  <joint name="joint_14.0" type="revolute"><parent link="link_13.0"/><child link="link_14.0"/>
    <origin xyz="0 0 0.0177"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.189" upper="1.644" velocity="0"/></joint>
  <link name="link_15.0"><collision><origin xyz="0 0 0.02115"/><geometry><box size="0.0196 0.0275 0.0423"/></geometry></collision></link>
  <joint name="joint_15.0" type="revolute"><parent link="link_14.0"/><child link="link_15.0"/>
    <origin xyz="0 0 0.0514"/><axis xyz="0 1 0"/><limit effort="0" lower="-0.162" upper="1.719" velocity="0"/></joint>
  <link name="link_15.0_tip"><collision><geometry><sphere radius="0.012"/></geometry></collision></link>
  <joint name="joint_15.0_tip" type="fixed"><parent link="link_15.0"/><child link="link_15.0_tip"/><origin xyz="0 0 0.0423"/></joint>
</robot>
