# The set of hand links touching the object. An empty array means "no contact".

std_msgs/Header header
HandContact[] contacts
# If false the object centre is the centroid of the contact points (SynGrasp's SGmakeObject).
bool has_object_center
geometry_msgs/Point object_center  # in the hand frame, metres; used if has_object_center
