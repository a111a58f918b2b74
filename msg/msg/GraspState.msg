# The result of one grasp analysis update of the graspkit node. All quantities SI
# (metres, newtons, N/m, N·m/rad), in the hand frame (header.frame_id), REP-103.
# No field is ever NaN: when status is not OK, what could not be computed is 0 (or empty)
# and status_message says why.

uint8 OK=0               # every analysis computed
uint8 NO_CONTACTS=1      # the contact set is empty
uint8 SINGULAR=2         # G·Kc·Gᵀ (or the hand compliance) is singular: no quasi-static maps, no stiffness
uint8 FORCE_INFEASIBLE=3 # no contact forces satisfy equilibrium, friction and force bounds (forces_status FORCES_INFEASIBLE)
uint8 INVALID_INPUT=4    # the last input was rejected (see status_message); previous valid inputs are kept

# Status of contact_forces (the force optimiser is a separate stage):
uint8 FORCES_NOT_COMPUTED=0      # optimisation off, or the grasp analysis is not OK: contact_forces is empty
uint8 FORCES_OPTIMAL=1           # contact_forces is the optimal solution
uint8 FORCES_INFEASIBLE=2        # the force problem is infeasible (status FORCE_INFEASIBLE; status_message names the binding constraints)
uint8 FORCES_NUMERICAL_FAILURE=3 # the solver gave no answer (status stays OK; status_message says why): contact_forces is empty

std_msgs/Header header    # stamp: the stamp of the joint state (or contact set) that caused the update
uint8 status
string status_message

HandContact[] contacts    # the contact set analysed, friction resolved to the value used
string[] joint_names      # model joints, in model order
float64[] joint_positions # the joint values used, rad

geometry_msgs/Point[] contact_points    # one per contact
geometry_msgs/Vector3[] contact_normals # inward unit normals, one per contact
geometry_msgs/Point object_center

uint32 grasp_matrix_cols  # rows of H: 3 per hard finger, 4 per soft finger, 6 per complete contact
float64[] grasp_matrix    # G, 6 × grasp_matrix_cols, row-major; rows 0..3 force (N per N), rows 3..6 moment (m)
float64[36] stiffness     # grasp stiffness K, 6 × 6 row-major: [N/m, N/rad; N, N·m/rad]

uint32 internal_forces_dim    # dimension of the controllable internal forces
uint32 rigid_body_motions_dim # dimension of the rigid-body synergy motions

float64 min_singular_value_g
float64 isotropy_index
float64 manipulability_ellipsoid_volume
float64 dist_singular_configuration
float64 uniformity_of_transformation
float64 ferrari_canny       # Ferrari–Canny ε (L1, torques over the largest contact distance), at a bounded rate; 0 if not evaluated
float64 ferrari_canny_age_s # age of ferrari_canny, s (0: evaluated at this update); -1: not evaluated for this contact set

uint8 forces_status          # FORCES_NOT_COMPUTED, FORCES_OPTIMAL or FORCES_INFEASIBLE
geometry_msgs/Vector3[] contact_forces  # optimal contact forces exerted on the object, N, one per contact (empty unless FORCES_OPTIMAL)
geometry_msgs/Vector3[] contact_moments # moment exerted by each contact, N·m (zero for hard fingers; empty unless FORCES_OPTIMAL)
float64 friction_margin      # min over frictional contacts of mu·f_n − |f_t| (soft: mu·f_n − |(f_t, m/e)|), N; 0 unless FORCES_OPTIMAL
float64 forces_age_s         # 0: forces solved at this update; > 0: last solve reused (forces.max_rate_hz); -1: no forces
float64 force_solve_time_us  # wall time of the last force solve, microseconds
float64[] synergy_reference  # synergy values z = S⁺(q − q0) of the joint values used
float64 compute_time_us      # wall time of this update inside the node, microseconds
