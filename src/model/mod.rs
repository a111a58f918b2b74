//! What a grasp is made of: the hand (kinematic chains from DH tables or URDF), its
//! forward kinematics and Jacobians, its synergies and underactuation, the contacts,
//! the object and the immutable grasp model built from them. Kinematics lives here
//! because the grasp model's geometry (contact points, J) is the kinematics of its hand.

pub mod contact;
pub mod grasp;
pub mod hand;
pub mod kinematics;
pub mod object;
pub mod synergy;
pub mod underactuation;
