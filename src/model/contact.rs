//! Contact models: which components of force and moment a contact transmits, and
//! where a contact sits on the hand (a finger link or the palm).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Contact model (SynGrasp's contact types 1, 2, 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactType {
    /// Point contact with friction: three force components.
    HardFinger,
    /// Adds the moment about the contact normal: four components.
    SoftFinger,
    /// Complete constraint: force and moment, six components.
    Complete,
}

impl ContactType {
    /// Number of rows this contact contributes to the selection matrix H.
    pub fn rows(self) -> usize {
        match self {
            ContactType::HardFinger => 3,
            ContactType::SoftFinger => 4,
            ContactType::Complete => 6,
        }
    }

    /// Number of moment rows (rows beyond the three force rows).
    pub fn moment_rows(self) -> usize {
        self.rows() - 3
    }
}

/// Where a contact is attached to the hand.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactSite {
    /// On a finger link, placed by `finger`, `link`, `alpha` and `offset`
    /// (SynGrasp's contacts).
    #[default]
    Link,
    /// On the palm: a point fixed in the hand frame, in the hand's unit. The
    /// palm has no joints, so the contact's rows of J are zero; the point moves
    /// only with the wrist pose ([`crate::model::kinematics::HandData::world_from_hand`]).
    Palm {
        /// The contact point in the hand frame.
        point: Point3<f64>,
    },
}

impl ContactSite {
    /// Whether this is a link contact (the default, not serialised).
    pub fn is_link(&self) -> bool {
        matches!(self, ContactSite::Link)
    }
}

/// A contact on the hand: on a finger link (SynGrasp's model, [`Contact::on_link`])
/// or on the palm ([`Contact::on_palm`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Finger index (0-based). Ignored (0) for a palm contact.
    pub finger: usize,
    /// Link index inside the finger (0-based). Ignored (0) for a palm contact.
    pub link: usize,
    /// Position along the link: 0 = link start, 1 = link end. Ignored (0) for a
    /// palm contact.
    pub alpha: f64,
    /// Contact model.
    #[serde(rename = "type")]
    pub kind: ContactType,
    /// Offset of the contact point from the link-axis point at `alpha`, in the
    /// link's frame (the joint frame after its rotation), in the hand's unit. Zero
    /// (SynGrasp's model) puts the contact on the link axis; a simulator's surface
    /// contact is off the axis by the link radius, and it moves with the link.
    /// Must be zero for a palm contact.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub offset: Vector3<f64>,
    /// Where the contact sits: a finger link (default) or the palm.
    #[serde(default, skip_serializing_if = "ContactSite::is_link")]
    pub site: ContactSite,
}

fn is_zero(v: &Vector3<f64>) -> bool {
    *v == Vector3::zeros()
}

impl Contact {
    /// A contact on the link axis at `alpha` (SynGrasp's `SGaddContact`).
    pub fn on_link(finger: usize, link: usize, alpha: f64, kind: ContactType) -> Self {
        Contact {
            finger,
            link,
            alpha,
            kind,
            offset: Vector3::zeros(),
            site: ContactSite::Link,
        }
    }

    /// A contact on the palm at `point`, fixed in the hand frame (hand's unit).
    ///
    /// Its rows of the hand Jacobian are zero (no joint moves it); its columns of
    /// G follow from its world position as for any contact. SynGrasp has no palm
    /// contacts (its `SGaddContact` needs a finger and a link).
    ///
    /// # Example
    /// ```
    /// use graspkit::model::contact::{Contact, ContactType};
    /// use nalgebra::Point3;
    /// let c = Contact::on_palm(Point3::new(10.0, 20.0, -5.0), ContactType::HardFinger);
    /// assert_eq!(c.palm_point(), Some(Point3::new(10.0, 20.0, -5.0)));
    /// ```
    pub fn on_palm(point: Point3<f64>, kind: ContactType) -> Self {
        Contact {
            finger: 0,
            link: 0,
            alpha: 0.0,
            kind,
            offset: Vector3::zeros(),
            site: ContactSite::Palm { point },
        }
    }

    /// The palm point (hand frame) of a palm contact; `None` for a link contact.
    pub fn palm_point(&self) -> Option<Point3<f64>> {
        match self.site {
            ContactSite::Link => None,
            ContactSite::Palm { point } => Some(point),
        }
    }

    /// Whether the contact is on the palm.
    pub fn is_on_palm(&self) -> bool {
        !self.site.is_link()
    }
}
