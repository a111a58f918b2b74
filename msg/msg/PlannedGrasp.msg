# One grasp of graspkit_msgs/srv/PlanGrasps.
geometry_msgs/Pose hand_pose          # pose of the hand frame in the object frame, m
string[] joint_names                  # model joints, in model order
float64[] joint_positions             # joint values after closing, rad
HandContact[] contacts                # the contacts found (hard fingers, the node's μ)
geometry_msgs/Point[] object_points   # contact points on the object surface, object frame, m
float64 score                         # the ranking metric's value
float64 min_singular_value_g
float64 isotropy_index
float64 manipulability_ellipsoid_volume
float64 dist_singular_configuration
float64 uniformity_of_transformation
float64 ferrari_canny
bool has_force_margin                 # false: no feasible squeeze (force_margin 0)
float64 force_margin                  # friction margin of the optimal internal forces, N
