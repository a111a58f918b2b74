# Node config of the underactuated1 sample bag (bags/underactuated1_gz_contacts.mcap):
# the SynGrasp underactuated1 hand (3 fingers × 2 joints, full actuation), contacts
# from a ros_gz_interfaces/Contacts stream on grasp/gz_contacts (one Gazebo collision
# per distal link). Everything else is the default config/node.yaml.
node_name: graspkit
namespace: /
frame_id: hand
hand: underactuated1
joint_map: {}
contacts: []
stiffness:
  contact: 1000.0
  joint: 1.0
  synergy: 1.0
  wrist: 1.0
gazebo:
  topic: grasp/gz_contacts
  contact_type: hard_finger
  mu: 0
  collisions:
    "hand::finger0_distal::collision": {finger: finger0, link: 1}
    "hand::finger1_distal::collision": {finger: finger1, link: 1}
    "hand::finger2_distal::collision": {finger: finger2, link: 1}
mu: 0.5
forces:
  optimize: true
  objective: margin
  fmin: 1.0
  fmax: 30.0
  torsional_coefficient: 0.002
  max_rate_hz: 100
ferrari_canny:
  rate_hz: 10
  edges: 8
topics:
  joint_states: /joint_states
  contacts: grasp/contacts
  external_wrench: grasp/external_wrench
  state: grasp/state
  object_wrench: grasp/object_wrench
  markers: grasp/markers
  diagnostics: /diagnostics
qos:
  joint_states: {reliability: best_effort, depth: 10}
  contacts: {reliability: reliable, depth: 10}
  outputs: {reliability: reliable, depth: 10}
markers: true
max_rate_hz: 0
diagnostics_period_s: 1.0
