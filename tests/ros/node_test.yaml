# Test configuration of tests/ros: the reference tripod scenario (paradigmatic hand,
# 4 Santello synergies, unit stiffness in N/mm) in SI, no default contacts, markers on.

# ROS node name and namespace (the command line's --node-name overrides node_name).
# The DDS domain is ROS_DOMAIN_ID (default 0); DDS traffic stays on loopback unless
# the command line's --network says otherwise.
node_name: graspkit
namespace: /
# frame_id of every published message: the hand (palm) frame of the model.
frame_id: hand

# Hand model: a built-in name (paradigmatic, human24, three_fingered, modular, dlr_ii,
# underactuated1) or a hand file (YAML/JSON, relative to this file; `length_unit: mm`
# files are converted to metres).
hand: paradigmatic
# Synergies: `santello: N` (the first N Santello synergies, paradigmatic hand only),
# `matrix: [[...], ...]` (one row per joint), or null for full actuation (S = I).
synergies:
  santello: 4
# Reference posture q0 (rad, model joint order) and the initial joint values until the
# first joint state: a list, or `santello_mean`. Absent: zeros.
posture: santello_mean

# sensor_msgs/JointState name -> model joint name. A name not listed here is matched
# to the model joint of that name (the paradigmatic hand's are thumb_j0 … little_j3);
# names matching nothing are ignored; model joints missing from a message keep their
# last value.
joint_map: {}

# The contact set in force until the first graspkit_msgs/HandContactArray arrives.
# finger: finger name; link: 0-based; alpha: 0 = link base, 1 = link end;
# type: hard_finger | soft_finger | complete; mu: friction coefficient, <= 0 or absent = `mu`.
contacts: []
# Object centre (m, hand frame) of that set; absent: the centroid of the contacts.
# object_center: [0.0, 0.05, 0.05]

# Stiffness: a scalar k (k·I) or a full symmetric positive definite matrix.
stiffness:
  contact: 1000.0   # 1 N/mm: the reference scenario's unit stiffness in SI
  joint: 0.001      # 1 N·mm/rad
  synergy: 0.001
  wrist: 1.0        # Kw (6×6), for environment-constrained analyses

# The Gazebo path: ros_gz_interfaces/Contacts with these (test) collision names.
gazebo:
  topic: grasp/gz_contacts
  contact_type: hard_finger
  collisions:
    "hand::thumb_distal::collision": {finger: thumb, link: 3}
    "hand::index_distal::collision": {finger: index, link: 3}
    "hand::middle_distal::collision": {finger: middle, link: 3}

# Default Coulomb friction coefficient μ of every contact without its own.
mu: 0.5

# Contact force optimisation (graspkit::forces: a clarabel SOCP, global optimum or a
# certificate of infeasibility): forces that balance the external wrench w of
# grasp/external_wrench (G·λ = −w), inside the friction cones, with
# fmin <= normal force and |force| <= fmax. GraspState carries the optimal force
# (and moment) of each contact and forces_status; grasp/object_wrench carries G·λ.
forces:
  optimize: true              # false: forces_status = FORCES_NOT_COMPUTED
  objective: margin           # margin (max. smallest friction margin) | min_normal | min_torque
  fmin: 1.0                   # N, minimum normal force
  fmax: 30.0                  # N, maximum force magnitude
  torsional_coefficient: 0.002  # m, soft fingers: |(f_t, m/e)| <= mu·f_n
  # Most solves per second; 0: solve at every update. Between solves GraspState
  # carries the last forces with forces_age_s > 0 and object_wrench is not published.
  max_rate_hz: 0

# Ferrari–Canny ε (L1 grasp wrench space, GraspIt!'s metric; ≈ 0.45 ms for 5 contacts ×
# 8 edges): at most rate_hz evaluations per second (0: never), the last value in
# GraspState with ferrari_canny_age_s. μ is the smallest of the contacts'.
ferrari_canny:
  rate_hz: 10
  edges: 8

topics:
  joint_states: /joint_states           # in: sensor_msgs/JointState
  contacts: grasp/contacts              # in: graspkit_msgs/HandContactArray
  external_wrench: grasp/external_wrench  # in: geometry_msgs/WrenchStamped (load on the object)
  state: grasp/state                    # out: graspkit_msgs/GraspState
  object_wrench: grasp/object_wrench    # out: geometry_msgs/WrenchStamped, net contact wrench G·λ
  markers: grasp/markers                # out: visualization_msgs/MarkerArray
  diagnostics: /diagnostics             # out: diagnostic_msgs/DiagnosticArray

# QoS. A best-effort subscription matches both best-effort (sensor data) and reliable
# publishers; a reliable one matches reliable publishers only.
qos:
  joint_states: {reliability: best_effort, depth: 10}
  contacts: {reliability: reliable, depth: 10}
  outputs: {reliability: reliable, depth: 10}

# Publish visualization_msgs/MarkerArray (links, contact points, normals, friction cones,
# force arrows, object centre, stiffness ellipsoid).
markers: true
# Most analysis updates per second; inputs arriving faster are coalesced (the latest
# values are analysed at the next slot). 0: one update per input message.
max_rate_hz: 0
# Period of /diagnostics, s.
diagnostics_period_s: 0.2
# Long, so that a loaded machine does not turn the diagnostics STALE between inputs
# (tests/ros/test_diagnostics.py sets a short one).
joint_state_timeout_s: 30.0
