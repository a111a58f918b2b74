# The Franka-style parallel-jaw gripper of parallel_jaw.urdf (kinematics of
# franka_description's franka_hand.xacro). Each finger is one prismatic joint; its link
# runs on the finger's inner face from the joint frame to the face centre. A thin link
# radius keeps the capsule close to the face it stands for.
urdf: parallel_jaw.urdf
palm: hand
tips:
  - {link: leftfinger_tip, name: left}
  - {link: rightfinger_tip, name: right}
link_radius: 0.002
