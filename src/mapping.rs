//! Mapping postural synergies from a human hand model onto a robotic hand with
//! different kinematics, in the object domain (SynGrasp 2.2 §3.4 and §4.8,
//! `SGmappingExample`, `mapping_A`, `mapping_SC`, `minboundsphere`).
//!
//! # Virtual sphere (Gioioso et al. 2013)
//! Reference points `p_i` of each hand (fingertips by default; any point of a link)
//! define a virtual sphere: the minimum-volume sphere enclosing them, of centre `o`
//! and radius `r` ([`min_bounding_sphere`], exact, Welzl's algorithm). A motion of
//! the sphere — centre velocity `ȯ`, angular velocity `ω`, relative radius rate
//! `ρ = ṙ / r` — moves the points by `ṗ_i = ȯ + ω × (p_i − o) + ρ (p_i − o)`, that is
//! `ṗ = A θ` with `θ = (ȯ, ω, ρ)` and `A_i = [I₃, −[p_i − o]×, p_i − o]`
//! ([`sphere_motion_matrix`]). The human synergies `S_h` move the human points by
//! `J_h S_h ż`; their best sphere motion is `θ_h = A_h⁺ J_h S_h ż`. The robot's sphere
//! follows scaled by `k = r_robot / r_human`: `ȯ_r = k ȯ_h`, `ω_r = ω_h`,
//! `ṙ_r = k ṙ_h` — with the relative rate as the seventh parameter,
//! `θ_r = K_c θ_h`, `K_c = diag(k I₃, I₃, 1)` ([`scale_matrix`]; SynGrasp's
//! `mapping_SC`, whose last entry is 1 for this reason). The robot joints follow by
//! kinematic inversion, so the mapped synergy matrix is
//!
//! `S_r = J_r⁺ A_r K_c A_h⁺ J_h S_h`.
//!
//! # Homogeneous transformation (Salvietti et al. 2014)
//! Instead of a rigid motion plus a uniform scaling, the human points' motion is
//! fitted by a general (linearised) homogeneous transformation about the sphere
//! centre, `ṗ_i = ḋ + Ṁ (p_i − o)`, twelve parameters `(ḋ, vec Ṁ)`; rotation, uniform
//! scaling, and also stretching and shear are kept. The same `Ṁ` and the translation
//! scaled by `k` are imposed on the robot's points: `S_r = J_r⁺ B_r K_t B_h⁺ J_h S_h`
//! with `B_i = [I₃, (p_i − o)ᵀ ⊗ I₃]` ([`transformation_motion_matrix`]) and
//! `K_t = diag(k I₃, I₉)`. When the human points move by a similarity, both methods
//! give the same robot motion. The human needs at least four reference points not
//! in one plane for the twelve parameters to be determined.
//!
//! The human sphere motion must be determined: at least three reference points not
//! on one line (four not in one plane for the transformation), else the mapping is
//! an error. The robot may have fewer (a two-finger gripper follows translation and
//! scaling); [`SynergyMapping::robot_motion_rank`] says how many parameters its
//! points can show, and [`SynergyMapping::tracking_residual`] how well its joints
//! realise the target point velocities (exactly, when `J_r` has full row rank).
//!
//! Everything is linear at the given postures (first order), as in SynGrasp; to
//! follow large motions, map again at the new postures.

use crate::error::{GraspError, GraspResult};
use crate::model::hand::HandModel;
use crate::model::kinematics::{forward_kinematics, HandData};
use crate::model::synergy::Synergies;
use nalgebra::{DMatrix, DVector, Matrix3, Point3, Vector3};

/// A point of a hand that defines the virtual object: on link `link` of finger
/// `finger`, at fraction `alpha` of the link (1 = link end), as contacts are placed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    /// Finger index (0-based).
    pub finger: usize,
    /// Link index inside the finger (0-based).
    pub link: usize,
    /// Position along the link: 0 = link start, 1 = link end.
    pub alpha: f64,
}

impl ReferencePoint {
    /// The fingertip of every finger (the end of its last link), in finger order:
    /// the default reference points.
    pub fn fingertips(hand: &HandModel) -> Vec<ReferencePoint> {
        hand.fingers
            .iter()
            .enumerate()
            .map(|(finger, f)| ReferencePoint {
                finger,
                link: f.joints.len() - 1,
                alpha: 1.0,
            })
            .collect()
    }
}

/// The minimum-volume sphere enclosing a point set.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundingSphere {
    /// Centre.
    pub center: Point3<f64>,
    /// Radius (the largest distance of a point from the centre).
    pub radius: f64,
    /// Indices of the points that determine the sphere (1 to 4, on its boundary).
    pub support: Vec<usize>,
}

/// Relative tolerance of the affine-independence test of support points.
const AFFINE_TOL: f64 = 1e-10;
/// Relative tolerance (of the squared extent) of the containment test.
const CONTAIN_TOL: f64 = 1e-13;

/// A sphere through up to four support points (centre in their affine hull).
#[derive(Debug, Clone, Copy)]
struct Ball {
    center: Vector3<f64>,
    r2: f64,
    support: [usize; 4],
    len: usize,
}

/// Welzl's algorithm with move-to-front (Gärtner's variant): the state is the
/// support stack and the current ball, which every successful push replaces.
struct Welzl<'a> {
    points: &'a [Vector3<f64>],
    order: Vec<usize>,
    stack: [usize; 4],
    depth: usize,
    ball: Ball,
    contain_tol: f64,
}

/// The smallest sphere with every point of `support` on its boundary, or `None`
/// when the points are (numerically) affinely dependent: duplicate, collinear
/// triple, coplanar quadruple.
fn boundary_ball(points: &[Vector3<f64>], support: &[usize]) -> Option<Ball> {
    let m = support.len();
    let p0 = points[support[0]];
    let mut idx = [0; 4];
    idx[..m].copy_from_slice(support);
    if m == 1 {
        return Some(Ball {
            center: p0,
            r2: 0.0,
            support: idx,
            len: 1,
        });
    }
    // c = p0 + Σ λ_j v_j with v_j = p_j − p0 and (c − p0)·v_j = |v_j|²/2.
    let mut v = [Vector3::zeros(); 3];
    for j in 1..m {
        v[j - 1] = points[support[j]] - p0;
    }
    // Affine independence by Gram–Schmidt, relative to each vector's length.
    let mut basis = [Vector3::zeros(); 3];
    for j in 0..m - 1 {
        let len = v[j].norm();
        let mut u = v[j];
        for b in basis.iter().take(j) {
            u -= b * b.dot(&u);
        }
        let un = u.norm();
        if len == 0.0 || un <= AFFINE_TOL * len {
            return None;
        }
        basis[j] = u / un;
    }
    let k = m - 1;
    let mut g = Matrix3::identity();
    let mut rhs = Vector3::zeros();
    for i in 0..k {
        for j in 0..k {
            g[(i, j)] = v[i].dot(&v[j]);
        }
        rhs[i] = 0.5 * v[i].norm_squared();
    }
    // The unused trailing block stays the identity with a zero right-hand side.
    let lambda = g.cholesky()?.solve(&rhs);
    let mut w = Vector3::zeros();
    for j in 0..k {
        w += v[j] * lambda[j];
    }
    Some(Ball {
        center: p0 + w,
        r2: w.norm_squared(),
        support: idx,
        len: m,
    })
}

impl Welzl<'_> {
    /// mb(order[..end], stack): the ball stays in `self.ball`.
    fn run(&mut self, end: usize) {
        if self.depth == 4 {
            return;
        }
        let mut i = 0;
        while i < end {
            let p = self.order[i];
            let d2 = (self.points[p] - self.ball.center).norm_squared();
            if d2 > self.ball.r2 + self.contain_tol {
                self.stack[self.depth] = p;
                if let Some(ball) = boundary_ball(self.points, &self.stack[..=self.depth]) {
                    self.ball = ball;
                    self.depth += 1;
                    self.run(i);
                    self.depth -= 1;
                    // Move to front: points that forced a new ball are tried first.
                    self.order.remove(i);
                    self.order.insert(0, p);
                }
                // A rejected push (p affinely dependent on the support) only happens
                // when p is outside by round-off: in exact arithmetic a point outside
                // mb(P, R) lies on the boundary of a ball through R ∪ {p}.
            }
            i += 1;
        }
    }
}

/// The exact minimum-volume sphere enclosing `points` (SynGrasp's
/// `minboundsphere`), by Welzl's algorithm with move-to-front.
///
/// Robust for degenerate sets (duplicates, collinear, coplanar, cocircular or
/// cospherical points): support sets that are affinely dependent are never formed.
/// The radius returned is the largest distance of a point from the centre, so every
/// point is inside.
///
/// # Errors
/// No points, or a non-finite coordinate ([`GraspError::InvalidParameter`],
/// [`GraspError::NotFinite`]).
///
/// # Example
/// ```
/// use nalgebra::Point3;
/// let pts = [Point3::new(0.0, 0.0, 0.0), Point3::new(2.0, 0.0, 0.0), Point3::new(1.0, 0.5, 0.0)];
/// let s = graspkit::mapping::min_bounding_sphere(&pts).unwrap();
/// assert!((s.radius - 1.0).abs() < 1e-12);
/// assert_eq!(s.support.len(), 2);
/// ```
pub fn min_bounding_sphere(points: &[Point3<f64>]) -> GraspResult<BoundingSphere> {
    if points.is_empty() {
        return Err(GraspError::InvalidParameter {
            name: "points".into(),
            reason: "no points: a bounding sphere needs at least one".into(),
        });
    }
    for (i, p) in points.iter().enumerate() {
        if let Some(k) = p.coords.iter().position(|v| !v.is_finite()) {
            return Err(GraspError::NotFinite {
                input: format!("points[{i}]"),
                index: k,
                value: p.coords[k],
            });
        }
    }
    let pts: Vec<Vector3<f64>> = points.iter().map(|p| p.coords).collect();
    let extent = pts
        .iter()
        .map(|p| (p - pts[0]).norm_squared())
        .fold(0.0_f64, f64::max);
    let mut w = Welzl {
        points: &pts,
        order: (0..pts.len()).collect(),
        stack: [0; 4],
        depth: 0,
        ball: Ball {
            center: pts[0],
            r2: -1.0,
            support: [0; 4],
            len: 0,
        },
        contain_tol: CONTAIN_TOL * extent,
    };
    w.run(pts.len());
    let center = w.ball.center;
    let r2 = pts
        .iter()
        .map(|p| (p - center).norm_squared())
        .fold(0.0_f64, f64::max);
    let mut support = w.ball.support[..w.ball.len].to_vec();
    support.sort_unstable();
    Ok(BoundingSphere {
        center: Point3::from(center),
        radius: r2.sqrt(),
        support,
    })
}

/// Skew-symmetric matrix `[v]×` (`[v]× u = v × u`).
use crate::math::frames::skew;

/// The sphere motion matrix `A` (3n × 7): rows `A_i = [I₃, −[p_i − o]×, p_i − o]`,
/// so that `A (ȯ, ω, ρ)` are the velocities of points moving with a sphere of centre
/// `o` that translates at `ȯ`, turns at `ω` and grows at the relative rate `ρ = ṙ/r`
/// (SynGrasp's `mapping_A`).
pub fn sphere_motion_matrix(points: &[Point3<f64>], center: &Point3<f64>) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(3 * points.len(), 7);
    for (i, p) in points.iter().enumerate() {
        let d = p - center;
        let r = 3 * i;
        a.view_mut((r, 0), (3, 3)).fill_with_identity();
        a.view_mut((r, 3), (3, 3)).copy_from(&(-skew(&d)));
        a.view_mut((r, 6), (3, 1)).copy_from(&d);
    }
    a
}

/// The transformation motion matrix `B` (3n × 12): rows
/// `B_i = [I₃, (p_i − o)ᵀ ⊗ I₃]`, so that `B (ḋ, vec Ṁ)` (`Ṁ` column-major) are the
/// velocities `ḋ + Ṁ (p_i − o)` of points under a linearised homogeneous
/// transformation about `o`.
pub fn transformation_motion_matrix(points: &[Point3<f64>], origin: &Point3<f64>) -> DMatrix<f64> {
    let mut b = DMatrix::zeros(3 * points.len(), 12);
    for (i, p) in points.iter().enumerate() {
        let d = p - origin;
        let r = 3 * i;
        b.view_mut((r, 0), (3, 3)).fill_with_identity();
        for c in 0..3 {
            for k in 0..3 {
                b[(r + k, 3 + 3 * c + k)] = d[c];
            }
        }
    }
    b
}

/// How the motion of the human reference points is described and transferred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MappingMethod {
    /// Virtual sphere: rigid motion plus uniform scaling, 7 parameters
    /// (Gioioso et al. 2013; SynGrasp's `SGmappingExample`).
    #[default]
    Sphere,
    /// Linearised homogeneous transformation, 12 parameters (Salvietti et al.
    /// 2014; SynGrasp guide §4.8).
    Transformation,
}

impl MappingMethod {
    /// Number of motion parameters (7 or 12).
    pub fn parameters(self) -> usize {
        match self {
            MappingMethod::Sphere => 7,
            MappingMethod::Transformation => 12,
        }
    }

    /// Lower-case name (`sphere`, `transformation`).
    pub fn name(self) -> &'static str {
        match self {
            MappingMethod::Sphere => "sphere",
            MappingMethod::Transformation => "transformation",
        }
    }

    /// The motion matrix of `points` about `origin` for this method.
    pub fn motion_matrix(self, points: &[Point3<f64>], origin: &Point3<f64>) -> DMatrix<f64> {
        match self {
            MappingMethod::Sphere => sphere_motion_matrix(points, origin),
            MappingMethod::Transformation => transformation_motion_matrix(points, origin),
        }
    }
}

impl std::str::FromStr for MappingMethod {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "sphere" => Ok(MappingMethod::Sphere),
            "transformation" | "homogeneous" => Ok(MappingMethod::Transformation),
            _ => Err(format!(
                "unknown mapping method `{s}` (sphere or transformation)"
            )),
        }
    }
}

/// The scaling matrix from human to robot motion parameters: `diag(k I₃, I₃, 1)`
/// for the sphere (centre velocity and radius rate scaled by `k`, rotation not;
/// the seventh parameter is the relative rate ṙ/r, equal on both hands), and
/// `diag(k I₃, I₉)` for the transformation (translation scaled, `Ṁ` not).
pub fn scale_matrix(method: MappingMethod, k: f64) -> DMatrix<f64> {
    let n = method.parameters();
    let mut m = DMatrix::identity(n, n);
    for i in 0..3 {
        m[(i, i)] = k;
    }
    m
}

/// Moore–Penrose pseudo-inverse by [`crate::math::linalg::checked_svd`], with singular
/// values at most `tol` treated as zero; returns it and the rank. With `tol = None`,
/// MATLAB's `pinv` default `max(m, n) · ε · σ_max`.
pub fn pseudo_inverse(m: &DMatrix<f64>, tol: Option<f64>) -> (DMatrix<f64>, usize) {
    let (rows, cols) = m.shape();
    if rows == 0 || cols == 0 {
        return (DMatrix::zeros(cols, rows), 0);
    }
    let svd = crate::math::linalg::checked_svd(m);
    let smax = svd.s.iter().copied().fold(0.0_f64, f64::max);
    let tol = tol.unwrap_or(rows.max(cols) as f64 * f64::EPSILON * smax);
    let mut out = DMatrix::zeros(cols, rows);
    let mut rank = 0;
    for (k, &s) in svd.s.iter().enumerate() {
        if s > tol {
            rank += 1;
            // out += v_k (1/s) u_kᵀ
            let v = svd.vt.row(k).transpose();
            let u = svd.u.column(k);
            out.ger(1.0 / s, &v, &u, 1.0);
        }
    }
    (out, rank)
}

/// World positions of reference points for the kinematics in `data`.
///
/// # Panics
/// For a point outside the hand (check with the mapping's validation first).
pub fn reference_positions(
    hand: &HandModel,
    data: &HandData,
    points: &[ReferencePoint],
) -> Vec<Point3<f64>> {
    points
        .iter()
        .map(|r| data.link_point(hand, r.finger, r.link, r.alpha))
        .collect()
}

/// Translational Jacobian of reference points (3n × nq): `∂p_i/∂q`, world-aligned,
/// the translational rows of the hand Jacobian of hard-finger contacts at the same
/// points (as [`crate::model::grasp::grasp_matrices`] builds them).
///
/// # Panics
/// For a point outside the hand.
pub fn reference_jacobian(
    hand: &HandModel,
    data: &HandData,
    points: &[ReferencePoint],
) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(3 * points.len(), hand.nq);
    for (i, r) in points.iter().enumerate() {
        let finger = &hand.fingers[r.finger];
        let p = data.link_point(hand, r.finger, r.link, r.alpha);
        for k in 0..=r.link {
            let jq = finger.first_joint + k;
            let (v, _) = crate::model::kinematics::joint_twist(hand, data, jq, &p);
            for a in 0..3 {
                j[(3 * i + a, jq)] = v[a];
            }
        }
    }
    j
}

/// One hand of a mapping: the model, its posture and its reference points.
#[derive(Debug, Clone, Copy)]
pub struct MappingSide<'a> {
    /// The hand model.
    pub hand: &'a HandModel,
    /// Joint values (rad, model order) at which the mapping is linearised.
    pub q: &'a [f64],
    /// Reference points (see [`ReferencePoint::fingertips`]).
    pub reference_points: &'a [ReferencePoint],
}

/// Settings of [`map_synergies`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MappingSettings {
    /// Sphere or homogeneous transformation.
    pub method: MappingMethod,
    /// Smallest admissible ratio σ_min/σ_max of the human motion matrix, with the
    /// point offsets measured in sphere radii (unit-free): below it the reference
    /// points are called collinear (coplanar for the transformation).
    pub rank_tolerance: f64,
    /// Singular values of the robot Jacobian below this fraction of the largest
    /// count as zero in `J_r⁺`. Larger than MATLAB's `pinv` default
    /// (`max(m, n) · ε`), which can invert round-off: a hand whose fingers are
    /// planar (the modular hand) has an exactly rank-deficient `J_r`.
    pub jacobian_rank_tolerance: f64,
}

impl Default for MappingSettings {
    fn default() -> Self {
        MappingSettings {
            method: MappingMethod::Sphere,
            rank_tolerance: 1e-6,
            jacobian_rank_tolerance: 1e-9,
        }
    }
}

/// The virtual object of one hand at its posture.
#[derive(Debug, Clone)]
pub struct VirtualObject {
    /// Reference point positions (hand frame, the model's length unit).
    pub points: Vec<Point3<f64>>,
    /// Their minimum enclosing sphere; its centre is the origin of the motion matrix.
    pub sphere: BoundingSphere,
    /// Translational Jacobian of the reference points (3n × nq).
    pub jacobian: DMatrix<f64>,
    /// Motion matrix (3n × 7 `A` or 3n × 12 `B`) about the sphere centre.
    pub motion_matrix: DMatrix<f64>,
}

/// The result of [`map_synergies`].
#[derive(Debug, Clone)]
pub struct SynergyMapping {
    /// Method used.
    pub method: MappingMethod,
    /// The human hand's virtual object.
    pub human: VirtualObject,
    /// The robot hand's virtual object.
    pub robot: VirtualObject,
    /// Scale `k = r_robot / r_human`.
    pub scale: f64,
    /// Scaling matrix (`K_c` or `K_t`).
    pub scale_matrix: DMatrix<f64>,
    /// Motion parameters of the human object per synergy, `A_h⁺ J_h S_h`
    /// (7 or 12 × nz): for the sphere `(ȯ, ω, ṙ/r)` per unit of each synergy.
    pub human_object_motion: DMatrix<f64>,
    /// Target velocities of the robot reference points per synergy,
    /// `A_r K A_h⁺ J_h S_h` (3n_r × nz).
    pub robot_point_velocities: DMatrix<f64>,
    /// The mapped synergy matrix `S_r` (robot joints × synergies).
    pub s_r: DMatrix<f64>,
    /// The robot posture the mapping is linearised at (the reference posture q0 of
    /// the mapped synergies).
    pub robot_q: DVector<f64>,
    /// Rank of the robot reference-point Jacobian.
    pub robot_jacobian_rank: usize,
    /// Rank of the robot motion matrix (7 or 12 when every parameter shows on the
    /// robot's points).
    pub robot_motion_rank: usize,
    /// `‖J_r S_r − A_r K A_h⁺ J_h S_h‖_F / ‖A_r K A_h⁺ J_h S_h‖_F`: 0 when the robot
    /// realises the target point velocities exactly.
    pub tracking_residual: f64,
    /// `‖(I − A_h A_h⁺) J_h S_h‖_F / ‖J_h S_h‖_F`: the share of the human points'
    /// motion the sphere (or transformation) does not describe.
    pub human_fit_residual: f64,
}

impl SynergyMapping {
    /// The mapped synergies, with the robot posture as reference posture.
    ///
    /// # Errors
    /// Non-finite entries (cannot happen for a successful mapping).
    pub fn synergies(&self) -> GraspResult<Synergies> {
        Synergies::new(self.s_r.clone(), self.robot_q.clone())
    }
}

fn mapping_error(field: String, reason: String) -> GraspError {
    GraspError::Mapping { field, reason }
}

fn validate_side(side: &str, s: &MappingSide) -> GraspResult<()> {
    let hand = s.hand;
    if s.q.len() != hand.nq {
        return Err(mapping_error(
            format!("{side}.q"),
            format!(
                "hand `{}` has {} joints, q has {} values",
                hand.name,
                hand.nq,
                s.q.len()
            ),
        ));
    }
    if let Some(i) = s.q.iter().position(|v| !v.is_finite()) {
        return Err(mapping_error(
            format!("{side}.q[{i}]"),
            format!("value {} is not finite", s.q[i]),
        ));
    }
    for (i, r) in s.reference_points.iter().enumerate() {
        let field = |f: &str| format!("{side}.reference_points[{i}].{f}");
        let finger = hand.fingers.get(r.finger).ok_or_else(|| {
            mapping_error(
                field("finger"),
                format!(
                    "finger {} does not exist: hand `{}` has {} fingers (0-based)",
                    r.finger,
                    hand.name,
                    hand.fingers.len()
                ),
            )
        })?;
        if r.link >= finger.joints.len() {
            return Err(mapping_error(
                field("link"),
                format!(
                    "link {} does not exist: finger {} (`{}`) has {} links (0-based)",
                    r.link,
                    r.finger,
                    finger.name,
                    finger.joints.len()
                ),
            ));
        }
        if !(0.0..=1.0).contains(&r.alpha) {
            return Err(mapping_error(
                field("alpha"),
                format!("alpha = {} is outside [0, 1]", r.alpha),
            ));
        }
    }
    Ok(())
}

fn virtual_object(
    side: &str,
    s: &MappingSide,
    method: MappingMethod,
) -> GraspResult<VirtualObject> {
    let mut data = HandData::new(s.hand);
    forward_kinematics(s.hand, &mut data, s.q)?;
    let points = reference_positions(s.hand, &data, s.reference_points);
    let field = format!("{side}.reference_points");
    if points.len() < 2 {
        return Err(mapping_error(
            field,
            format!(
                "{} reference point(s): the virtual sphere needs at least 2 (3 not on one line on the human hand)",
                points.len()
            ),
        ));
    }
    let sphere = min_bounding_sphere(&points)?;
    let extent = points
        .iter()
        .map(|p| p.coords.amax())
        .fold(1.0_f64, f64::max);
    if sphere.radius <= 1e-12 * extent {
        return Err(mapping_error(
            field,
            "the reference points coincide: the virtual sphere has radius 0".into(),
        ));
    }
    let jacobian = reference_jacobian(s.hand, &data, s.reference_points);
    let motion_matrix = method.motion_matrix(&points, &sphere.center);
    Ok(VirtualObject {
        points,
        sphere,
        jacobian,
        motion_matrix,
    })
}

/// Singular values of the motion matrix with offsets in sphere radii (unit-free).
fn normalized_singular_values(obj: &VirtualObject) -> Vec<f64> {
    let mut m = obj.motion_matrix.clone();
    let r = obj.sphere.radius;
    for c in 3..m.ncols() {
        m.column_mut(c).scale_mut(1.0 / r);
    }
    crate::math::linalg::checked_svd(&m)
        .s
        .iter()
        .copied()
        .collect()
}

fn relative_rank(sv: &[f64], tol: f64) -> usize {
    let smax = sv.iter().copied().fold(0.0_f64, f64::max);
    sv.iter().filter(|s| **s > tol * smax).count()
}

/// Maps the human synergies `human_synergies` (S_h, human joints × nz, at
/// `human.q`) onto the robot hand at `robot.q`: `S_r = J_r⁺ A_r K A_h⁺ J_h S_h`
/// (see the module documentation).
///
/// # Errors
/// [`GraspError::Mapping`] naming the field: a q of the wrong length or not finite,
/// a reference point outside its hand, too few reference points, reference points
/// that coincide, human points on one line (in one plane for the transformation);
/// [`GraspError::SizeMismatch`] when S_h does not match the human hand.
///
/// # Performance
/// Allocates; a few SVDs of matrices of the size of the hands (tens of rows).
pub fn map_synergies(
    human: &MappingSide,
    human_synergies: &DMatrix<f64>,
    robot: &MappingSide,
    settings: &MappingSettings,
) -> GraspResult<SynergyMapping> {
    validate_side("human", human)?;
    validate_side("robot", robot)?;
    if human_synergies.nrows() != human.hand.nq || human_synergies.ncols() == 0 {
        return Err(mapping_error(
            "human.synergies".into(),
            format!(
                "synergy matrix is {}×{}, hand `{}` has {} joints (and at least one synergy is needed)",
                human_synergies.nrows(),
                human_synergies.ncols(),
                human.hand.name,
                human.hand.nq
            ),
        ));
    }
    if let Some(i) = human_synergies.iter().position(|v| !v.is_finite()) {
        return Err(GraspError::NotFinite {
            input: "human synergy matrix".into(),
            index: i,
            value: human_synergies[i],
        });
    }
    let method = settings.method;
    let np = method.parameters();
    let h = virtual_object("human", human, method)?;
    let r = virtual_object("robot", robot, method)?;
    let sv = normalized_singular_values(&h);
    let rank = relative_rank(&sv, settings.rank_tolerance);
    if rank < np {
        let (need, shape) = match method {
            MappingMethod::Sphere => (3, "not on one line"),
            MappingMethod::Transformation => (4, "not in one plane"),
        };
        return Err(mapping_error(
            "human.reference_points".into(),
            format!(
                "{} reference point(s) determine only {rank} of the {np} {} motion parameters: at least {need} points {shape} are needed",
                h.points.len(),
                method.name()
            ),
        ));
    }
    let robot_motion_rank = relative_rank(&normalized_singular_values(&r), settings.rank_tolerance);
    let scale = r.sphere.radius / h.sphere.radius;
    let k = scale_matrix(method, scale);
    let (a_h_pinv, _) = pseudo_inverse(&h.motion_matrix, None);
    let js_h = &h.jacobian * human_synergies;
    let human_object_motion = &a_h_pinv * &js_h;
    let robot_point_velocities = &r.motion_matrix * (&k * &human_object_motion);
    let jr_max = crate::math::linalg::checked_svd(&r.jacobian)
        .s
        .iter()
        .copied()
        .fold(0.0_f64, f64::max);
    let (j_r_pinv, robot_jacobian_rank) =
        pseudo_inverse(&r.jacobian, Some(settings.jacobian_rank_tolerance * jr_max));
    let s_r = &j_r_pinv * &robot_point_velocities;
    let target = robot_point_velocities.norm();
    let tracking_residual = if target > 0.0 {
        (&r.jacobian * &s_r - &robot_point_velocities).norm() / target
    } else {
        0.0
    };
    let human_motion = js_h.norm();
    let human_fit_residual = if human_motion > 0.0 {
        (&h.motion_matrix * &human_object_motion - &js_h).norm() / human_motion
    } else {
        0.0
    };
    Ok(SynergyMapping {
        method,
        human: h,
        robot: r,
        scale,
        scale_matrix: k,
        human_object_motion,
        robot_point_velocities,
        s_r,
        robot_q: DVector::from_column_slice(robot.q),
        robot_jacobian_rank,
        robot_motion_rank,
        tracking_residual,
        human_fit_residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn sphere_of_simple_sets() {
        let s = min_bounding_sphere(&[p(1.0, 2.0, 3.0)]).unwrap();
        assert_eq!(
            (s.center, s.radius, s.support.clone()),
            (p(1.0, 2.0, 3.0), 0.0, vec![0])
        );
        // Regular tetrahedron: all four on the boundary.
        let t = [
            p(1.0, 1.0, 1.0),
            p(1.0, -1.0, -1.0),
            p(-1.0, 1.0, -1.0),
            p(-1.0, -1.0, 1.0),
        ];
        let s = min_bounding_sphere(&t).unwrap();
        assert!(s.center.coords.norm() < 1e-12);
        assert!((s.radius - 3f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.support, vec![0, 1, 2, 3]);
        // Obtuse triangle: the long edge's midpoint ball.
        let s =
            min_bounding_sphere(&[p(0.0, 0.0, 0.0), p(4.0, 0.0, 0.0), p(2.0, 0.1, 0.0)]).unwrap();
        assert!((s.center - p(2.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(s.support, vec![0, 1]);
        // Duplicates and collinear points.
        let s = min_bounding_sphere(&[
            p(0.0, 0.0, 0.0),
            p(0.0, 0.0, 0.0),
            p(1.0, 1.0, 1.0),
            p(3.0, 3.0, 3.0),
            p(3.0, 3.0, 3.0),
        ])
        .unwrap();
        assert!((s.center - p(1.5, 1.5, 1.5)).norm() < 1e-12);
        assert!((s.radius - 1.5 * 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn sphere_rejects_bad_input() {
        assert!(matches!(
            min_bounding_sphere(&[]),
            Err(GraspError::InvalidParameter { .. })
        ));
        assert!(matches!(
            min_bounding_sphere(&[p(0.0, f64::NAN, 0.0)]),
            Err(GraspError::NotFinite { .. })
        ));
    }

    #[test]
    fn motion_matrices_describe_their_motions() {
        let pts = [p(1.0, 0.0, 0.5), p(-0.3, 2.0, 0.1), p(0.4, -1.0, 1.5)];
        let o = p(0.2, 0.3, 0.4);
        let (v, w, rho) = (
            Vector3::new(0.1, -0.2, 0.3),
            Vector3::new(0.5, 0.1, -0.4),
            0.7,
        );
        let theta = DVector::from_vec(vec![v.x, v.y, v.z, w.x, w.y, w.z, rho]);
        let a = sphere_motion_matrix(&pts, &o);
        let pd = &a * &theta;
        for (i, q) in pts.iter().enumerate() {
            let expected = v + w.cross(&(q - o)) + (q - o) * rho;
            assert!((pd.fixed_rows::<3>(3 * i) - expected).norm() < 1e-14);
        }
        // The same similarity as a homogeneous transformation: Ṁ = [ω]× + ρ I.
        let m = skew(&w) + Matrix3::identity() * rho;
        let mut phi = DVector::zeros(12);
        phi.fixed_rows_mut::<3>(0).copy_from(&v);
        for c in 0..3 {
            for k in 0..3 {
                phi[3 + 3 * c + k] = m[(k, c)];
            }
        }
        let b = transformation_motion_matrix(&pts, &o);
        assert!((&b * &phi - pd).norm() < 1e-14);
    }

    #[test]
    fn pseudo_inverse_of_rank_deficient_matrix() {
        let m = DMatrix::from_row_slice(3, 2, &[1.0, 2.0, 2.0, 4.0, 3.0, 6.0]);
        let (pi, rank) = pseudo_inverse(&m, None);
        assert_eq!(rank, 1);
        // Penrose conditions.
        assert!((&m * &pi * &m - &m).amax() < 1e-12);
        assert!((&pi * &m * &pi - &pi).amax() < 1e-12);
        assert!(((&m * &pi).transpose() - &m * &pi).amax() < 1e-12);
    }

    #[test]
    fn scale_matrices() {
        let k = scale_matrix(MappingMethod::Sphere, 2.0);
        assert_eq!(
            k.diagonal().as_slice(),
            &[2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0]
        );
        let k = scale_matrix(MappingMethod::Transformation, 0.5);
        assert_eq!(k.nrows(), 12);
        assert_eq!(k.trace(), 1.5 + 9.0);
    }
}
