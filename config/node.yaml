# Configuration of `graspkit node` (the default; `graspkit node --config FILE`).
# Every key is optional in a config file: an absent key (or an absent key of a block
# that is given, e.g. `forces: {fmax: 50}`) has its value here. `synergies`,
# `posture` and `contacts` below are the paradigmatic hand's: with another `hand`,
# absent ones mean full actuation, zero posture and no contact set until a
# HandContactArray arrives. Unknown keys are refused with their line.
# Every quantity is SI (REP-103): metres, radians, newtons, N/m, N·m/rad.
# Built-in SynGrasp hands are in millimetres and are converted to metres at load.
# The rates, mu, force settings, ferrari_canny, markers, markers_rate_hz,
# max_contacts, diagnostics_period_s and use_sim_time are also ROS 2 parameters of the node
# (`ros2 param set /graspkit mu 0.8`): the values here are their start values
# (docs/node.md, "Parameters").

# ROS node name and namespace (the command line's --node-name overrides node_name).
# The DDS domain is ROS_DOMAIN_ID (default 0); DDS traffic stays on loopback unless
# the command line's --network says otherwise.
node_name: graspkit
namespace: /
# frame_id of every published message: the hand (palm) frame. null: the hand's own
# frame, the palm link of a URDF or robot_description hand, `hand` for the others.
# Inputs stamped in another frame (external wrench, object centre, Gazebo contacts)
# are transformed into it with /tf and /tf_static.
frame_id: null

# Hand model: a built-in name (paradigmatic, human24, three_fingered, modular, dlr_ii,
# underactuated1), a hand file (YAML/JSON, relative to this file; `length_unit: mm`
# files are converted to metres), a URDF file (`hand.urdf`: palm = root link, fingers
# found) or a URDF hand description (`{urdf: hand.urdf, palm: .., tips: [..]}` in a
# YAML file, e.g. config/hands/three_fingered_urdf.yaml), or `robot_description`:
# the URDF string on the robot_description topic (std_msgs/String, transient local,
# as robot_state_publisher publishes it), read once at start-up.
hand: paradigmatic
# With `hand: robot_description` (every key optional):
# robot_description:
#   topic: /robot_description
#   timeout_s: 10          # wait this long for the URDF at start-up
#   palm: palm             # absent: the root link
#   tips: [finger0_tip, {link: finger1_tip, name: finger1, point: [0, 0, 0.01]}]
#   link_radius: 0.008     # m
# Synergies: `santello: N` (the first N Santello synergies, paradigmatic hand only),
# `matrix: [[...], ...]` (one row per joint), `file: PATH` (a synergy file such as
# `graspkit map-synergies --out` writes, relative to this file), or absent for full
# actuation (S = I; `synergies: null` with the paradigmatic hand).
synergies:
  santello: 4
# Reference posture q0 (rad, model joint order) and the initial joint values until the
# first joint state: a list, or `santello_mean`. Absent (other hands) or null: zeros.
posture: santello_mean

# sensor_msgs/JointState name -> model joint name. A name not listed here is matched
# to the model joint of that name (the paradigmatic hand's are thumb_j0 … little_j3);
# names matching nothing are ignored; model joints missing from a message keep their
# last value.
joint_map: {}

# The contact set in force until the first graspkit_msgs/HandContactArray arrives.
# finger: finger name; link: 0-based; alpha: 0 = link base, 1 = link end;
# type: hard_finger | soft_finger | complete; mu: friction coefficient, <= 0 or absent = `mu`.
contacts:
  - {finger: thumb, link: 3, alpha: 1.0, type: hard_finger}
  - {finger: index, link: 3, alpha: 1.0, type: hard_finger}
  - {finger: middle, link: 3, alpha: 1.0, type: hard_finger}
# Object centre (m, hand frame) of that set; absent: the centroid of the contacts.
# object_center: [0.0, 0.05, 0.05]

# Stiffness: a scalar k (k·I) or a full symmetric positive definite matrix.
stiffness:
  contact: 1000.0   # Kc, N/m per force row (N·m/rad per moment row)
  joint: 1.0        # Kq, N·m/rad
  synergy: 1.0      # Kz, in the units of the synergy coordinates
  wrist: 1.0        # Kw (6×6), for environment-constrained analyses

# Optional Gazebo input: ros_gz_interfaces/Contacts of a contact sensor (through
# ros_gz_bridge). Each Contact whose collision1 or collision2 is listed becomes one
# contact of that link: the mean position is projected on the link to get alpha, the
# mean normal is used (oriented into the object). Contacts between unlisted collisions
# are ignored. A message replaces the contact set.
# gazebo:
#   topic: grasp/gz_contacts
#   frame_id: world      # frame of positions when a message names none (absent: the hand frame)
#   contact_type: hard_finger
#   mu: 0                # <= 0: `mu`
#   collisions:
#     "hand::index_distal::collision": {finger: index, link: 3}

# Default Coulomb friction coefficient μ of every contact without its own.
mu: 0.5

# Contact force optimisation (graspkit::optimize: a clarabel SOCP, global optimum or a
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
  # Most solves per second; 0 (the default): solve at every update. Above 0, between
  # solves GraspState carries the last forces with forces_age_s > 0 and object_wrench
  # is not published; every joint state is still analysed (G, K, metrics). A solve
  # takes a median of ~15-17 µs for 5 fingertips; the node with a solve per update at
  # 1 kHz takes 19-20 % of a core on a 2-core machine (15-16 % at 100 Hz;
  # scripts/bench_node.py; 24-28 % in the machine's spells at half its speed). The
  # first update of a new contact set always solves.
  max_rate_hz: 0

# Ferrari–Canny ε (L1 grasp wrench space, GraspIt!'s metric; ≈ 0.45 ms for 5 contacts ×
# 8 edges): at most rate_hz evaluations per second (0: never), the last value in
# GraspState with ferrari_canny_age_s. μ is the smallest of the contacts'.
ferrari_canny:
  rate_hz: 10
  edges: 8

topics:
  joint_states: joint_states            # in: sensor_msgs/JointState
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
markers: false
# Most MarkerArrays per second: the latest GraspState's markers, at most this often;
# the last update's markers are always published (at most 1/markers_rate_hz late).
# 0: markers with every GraspState.
markers_rate_hz: 30
# Most contacts of a contact set (HandContactArray, Gazebo report, `contacts` above):
# a larger set is refused with INVALID_INPUT (the analysis grows with the contacts).
max_contacts: 64
# Most analysis updates per second; inputs arriving faster are coalesced (the latest
# values are analysed at the next slot). 0: one update per input message.
max_rate_hz: 0
# Period of /diagnostics, s.
diagnostics_period_s: 1.0
# /diagnostics is WARN until the first joint state arrives (after this long: "none
# received"), and STALE when none has arrived for this long since the last one, s.
joint_state_timeout_s: 1.0
# Stamps, rate limits, ages, the joint-state timeout and the diagnostics period
# follow the simulated time of /clock (rosgraph_msgs/Clock: Gazebo, `ros2 bag play
# --clock`) instead of the system clock; before the first /clock the time is 0.
use_sim_time: false
