# The Robotiq 2F-85-style gripper of robotiq_2f85_style.urdf (ros2_robotiq_gripper's
# robotiq_2f_85_macro.urdf.xacro). Two fingers of two joints each (outer knuckle, finger
# tip); the pad point is the finger tip link's centre of mass.
urdf: robotiq_2f85_style.urdf
palm: robotiq_85_base_link
tips:
  - {link: robotiq_85_left_finger_tip_link, name: left, point: [-0.01456706, -0.0008, 0.01649701]}
  - {link: robotiq_85_right_finger_tip_link, name: right, point: [0.01456706, 0.00005, 0.01649701]}
link_radius: 0.006
