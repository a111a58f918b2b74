//! The distance from the origin to the boundary of the convex hull of a point set
//! in R⁶, without building the whole hull: an expanding polytope search (the EPA of
//! collision detection, van den Bergen 2001, in six dimensions; Zheng 2013 uses the
//! same idea for the Ferrari–Canny metric).
//!
//! The search keeps a simplicial polytope `Q` whose vertices are input points, so
//! `Q ⊆ P = conv(points)`. While the origin is strictly inside `Q`, the distance
//! `δ` from the origin to `Q`'s nearest facet is a lower bound of the distance to
//! `P`'s boundary, and `h_P(n) = maxᵢ n·pᵢ` along that facet's outward normal `n`
//! an upper bound. When the two agree the facet lies on `P`'s boundary and `δ` is
//! the answer; otherwise the point attaining `h_P(n)` lies beyond the facet and is
//! added (the facets it sees are replaced by a cone from their horizon). Before the
//! origin is inside, the same step — the facet with the smallest signed distance —
//! moves `Q` towards it, and a facet with every point on or below its plane
//! through or behind the origin proves the origin is not strictly inside `P`.
//!
//! Grasp wrench sets (tens of points) have thousands of hull facets, of which the
//! search builds a few hundred. [`hull_distance`] runs the search in floating
//! point; round-off that would make `Q` inconsistent (a horizon that does not
//! close, a facet through the interior point) is detected and reported as
//! [`HullDistance::Undecided`]. [`HullDistance::exact`] runs the same search on
//! the same inputs in exact integer arithmetic, where it always decides (see its
//! documentation); it is the caller's fallback.

use nalgebra::{DMatrix, Matrix6, Vector6, QR};
use std::cmp::Ordering;

/// What the search established about the origin and `conv(points)`.
#[derive(Debug, Clone, PartialEq)]
pub enum HullDistance {
    /// The origin is strictly inside: the distance to the nearest boundary facet.
    Inside {
        /// Distance from the origin to the nearest facet of the hull.
        distance: f64,
        /// Outward unit normal of that facet.
        normal: Vector6<f64>,
        /// Facets of the search polytope when it stopped.
        facets: usize,
        /// Points that became vertices of the search polytope.
        vertices: usize,
    },
    /// Every point lies on or below a hyperplane whose offset is within the
    /// tolerance of the origin or behind it: the origin is not strictly inside.
    /// (In [`HullDistance::exact`] the tolerance is zero.)
    NotInside,
    /// The point set is flat or round-off made the polytope inconsistent: run
    /// [`HullDistance::exact`]. From [`HullDistance::exact`] itself: the input is
    /// not a 6-row matrix of finite values.
    Undecided,
}

impl HullDistance {
    /// [`hull_distance`] in exact arithmetic: the points' coordinates are the
    /// exact binary fractions they are as `f64`, scaled to integers by one power of
    /// two, and every predicate (which side of a facet's plane a point lies on,
    /// which of two facets is nearer the origin, whether seven points are affinely
    /// independent) is decided on big integers without rounding.
    ///
    /// It always decides a 6-row matrix of finite values. With exact predicates the
    /// initial simplex is affinely independent (chosen by exact elimination; a set
    /// without seven such points is flat, so the origin is not strictly inside),
    /// every point added lies strictly beyond a facet, so each cone facet (the
    /// point and a horizon ridge of that facet) is a non-degenerate simplex whose
    /// plane the interior point is strictly below, the facets seen from the point
    /// are connected and their horizon closes: none of the consistency checks can
    /// fail, and each step adds a point that is not yet a vertex, so the search
    /// stops within `m` steps with a facet that supports the set. Points on a
    /// facet's plane are not beyond it, so coplanar points (the cube's facets,
    /// the edges of one friction cone) are no special case.
    ///
    /// The distance and normal are rounded from the exact facet plane (a few
    /// units in the last place); `NotInside` means the origin is exactly on or
    /// outside the boundary, with no tolerance. It costs tens of times the
    /// floating-point search: the fallback, not the default.
    pub fn exact(points: &DMatrix<f64>) -> HullDistance {
        if points.nrows() != 6 || points.iter().any(|v| !v.is_finite()) {
            return HullDistance::Undecided;
        }
        let m = points.ncols();
        if m < 7 {
            // Fewer than seven points are flat.
            return HullDistance::NotInside;
        }
        let mut kernel = exact::Kernel::new(points);
        let (order, _) = pivot_order(points, points.amax());
        let Some(simplex) = kernel.simplex(&order) else {
            return HullDistance::NotInside;
        };
        search(&kernel, &simplex, m)
    }
}

/// The geometric predicates of the search, in floating point ([`FloatKernel`]) or
/// exact arithmetic ([`exact::Kernel`]).
trait Kernel {
    /// A facet's hyperplane, oriented away from the interior point.
    type Plane: Clone;
    /// The plane through six points, or `None` when they are (nearly) affinely
    /// dependent or it passes (nearly) through the interior point.
    fn plane(&self, v: &[usize; 6]) -> Option<Self::Plane>;
    /// Whether point `i` lies beyond `plane` (by more than the tolerance).
    fn beyond(&self, plane: &Self::Plane, i: usize) -> bool;
    /// The point farthest beyond `plane`, `None` when none is (the plane supports
    /// the set).
    fn farthest_beyond(&self, plane: &Self::Plane) -> Option<usize>;
    /// Orders two planes by the origin's signed distance below them.
    fn cmp(&self, a: &Self::Plane, b: &Self::Plane) -> Ordering;
    /// Whether the origin lies on or beyond `plane` (within the tolerance).
    fn origin_not_below(&self, plane: &Self::Plane) -> bool;
    /// The origin's distance below `plane` and its outward unit normal.
    fn distance(&self, plane: &Self::Plane) -> (f64, Vector6<f64>);
}

/// One facet of the search polytope: a 5-simplex of point indices.
#[derive(Clone)]
struct Facet<P> {
    /// Point indices.
    v: [usize; 6],
    /// `nb[k]`: the facet across the ridge opposite `v[k]`.
    nb: [usize; 6],
    /// Its hyperplane.
    plane: P,
    alive: bool,
}

/// Relative tolerance: of the support gap that counts as convergence, of the
/// distance beyond a facet that counts as seeing it, in units of the largest
/// coordinate: far below what Qhull's joggle moves its facets by (up to 1e-9 of
/// the largest coordinate in tests/hull_distance.rs).
const TOL: f64 = 1e-12;

/// The distance from the origin to the boundary of the convex hull of the columns
/// of `points` (6 × m, m ≥ 7), in floating point. See the [module
/// documentation](self).
pub fn hull_distance(points: &DMatrix<f64>) -> HullDistance {
    let m = points.ncols();
    if points.nrows() != 6 || m < 7 {
        return HullDistance::Undecided;
    }
    if points.iter().any(|v| !v.is_finite()) {
        return HullDistance::Undecided;
    }
    let scale = points.amax();
    if scale <= 0.0 {
        return HullDistance::Undecided;
    }
    let Some(simplex) = initial_simplex(points, scale) else {
        return HullDistance::Undecided;
    };
    // An interior point of every later polytope (they all contain the simplex):
    // it orients the facets.
    let mut interior = Vector6::zeros();
    for &i in &simplex {
        interior += points.fixed_view::<6, 1>(0, i);
    }
    let kernel = FloatKernel {
        points,
        interior: interior / 7.0,
        tol: TOL * scale,
    };
    search(&kernel, &simplex, m)
}

/// The expanding polytope search from the 7-point `simplex` over `m` points.
fn search<K: Kernel>(k: &K, simplex: &[usize; 7], m: usize) -> HullDistance {
    let mut used = vec![false; m];
    let mut facets: Vec<Facet<K::Plane>> = Vec::with_capacity(512);
    for s in 0..7 {
        let mut v = [0; 6];
        let mut nb = [0; 6];
        for (slot, j) in (0..7).filter(|&j| j != s).enumerate() {
            v[slot] = simplex[j];
            // The facet omitting simplex[j] shares every vertex but simplex[j].
            nb[slot] = j;
        }
        let Some(plane) = k.plane(&v) else {
            return HullDistance::Undecided;
        };
        facets.push(Facet {
            v,
            nb,
            plane,
            alive: true,
        });
        used[simplex[s]] = true;
    }
    let mut vertices = 7;
    let mut visible: Vec<usize> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut seen: Vec<bool> = Vec::new();
    // (sorted 4 shared ridge vertices, facet, slot) of each new facet's side ridges.
    let mut sides: Vec<([usize; 4], usize, usize)> = Vec::new();

    // Each step adds one point, so m steps bound the search.
    for _ in 0..=m {
        let Some(f) = facets
            .iter()
            .enumerate()
            .filter(|(_, f)| f.alive)
            .min_by(|a, b| k.cmp(&a.1.plane, &b.1.plane))
            .map(|(i, _)| i)
        else {
            return HullDistance::Undecided;
        };
        let Some(p) = k.farthest_beyond(&facets[f].plane) else {
            // `facets[f]` supports P.
            if k.origin_not_below(&facets[f].plane) {
                // A plane through or in front of the origin with every point below.
                return HullDistance::NotInside;
            }
            let (distance, normal) = k.distance(&facets[f].plane);
            return HullDistance::Inside {
                distance,
                normal,
                facets: facets.iter().filter(|f| f.alive).count(),
                vertices,
            };
        };
        if used[p] {
            // A vertex of Q beyond one of Q's facets: round-off broke convexity.
            return HullDistance::Undecided;
        }

        // The facets `p` sees: connected, found from `f` across ridges.
        seen.clear();
        seen.resize(facets.len(), false);
        visible.clear();
        stack.clear();
        stack.push(f);
        seen[f] = true;
        while let Some(g) = stack.pop() {
            visible.push(g);
            for &h in &facets[g].nb {
                if !seen[h] && k.beyond(&facets[h].plane, p) {
                    seen[h] = true;
                    stack.push(h);
                }
            }
        }

        // A cone from `p` over the horizon: each ridge between a visible and a
        // hidden facet spans a new facet with `p`.
        let first_new = facets.len();
        sides.clear();
        for &g in &visible {
            for s in 0..6 {
                let h = facets[g].nb[s];
                if seen[h] {
                    // Marked facets are the visible ones.
                    continue;
                }
                let mut v = [p; 6];
                let mut slot = 0;
                for (j, &vj) in facets[g].v.iter().enumerate() {
                    if j != s {
                        v[slot] = vj;
                        slot += 1;
                    }
                }
                let Some(plane) = k.plane(&v) else {
                    return HullDistance::Undecided;
                };
                let id = facets.len();
                let mut nb = [usize::MAX; 6];
                nb[5] = h;
                // The hidden neighbour now borders the new facet.
                match facets[h].nb.iter().position(|&x| x == g) {
                    Some(back) => facets[h].nb[back] = id,
                    None => return HullDistance::Undecided,
                }
                facets.push(Facet {
                    v,
                    nb,
                    plane,
                    alive: true,
                });
                for j in 0..5 {
                    let mut key = [0; 4];
                    let mut t = 0;
                    for (i, &vi) in v[..5].iter().enumerate() {
                        if i != j {
                            key[t] = vi;
                            t += 1;
                        }
                    }
                    key.sort_unstable();
                    sides.push((key, id, j));
                }
            }
        }
        // New facets meet in pairs along ridges through `p`: each key exactly twice.
        sides.sort_unstable_by_key(|s| s.0);
        if !sides.len().is_multiple_of(2) {
            return HullDistance::Undecided;
        }
        let mut last_key = None;
        for pair in sides.chunks_exact(2) {
            let (a, b) = (pair[0], pair[1]);
            if a.0 != b.0 || a.1 == b.1 || last_key == Some(a.0) {
                return HullDistance::Undecided;
            }
            last_key = Some(a.0);
            facets[a.1].nb[a.2] = b.1;
            facets[b.1].nb[b.2] = a.1;
        }
        if first_new == facets.len() {
            return HullDistance::Undecided;
        }
        for &g in &visible {
            facets[g].alive = false;
        }
        used[p] = true;
        vertices += 1;
    }
    HullDistance::Undecided
}

/// Seven affinely independent points, or `None` when the points are (nearly)
/// flat: the first seven of [`pivot_order`].
fn initial_simplex(points: &DMatrix<f64>, scale: f64) -> Option<[usize; 7]> {
    let (order, independent) = pivot_order(points, scale);
    if !independent {
        return None;
    }
    let mut s = [0; 7];
    s.copy_from_slice(&order[..7]);
    Some(s)
}

/// Every point index in the order an initial simplex should take them: the point
/// farthest from the mean, then the others as a column-pivoted QR of the
/// differences to it picks them (nalgebra pivots on the largest remaining entry, a
/// greedy choice for a well-shaped simplex). The flag: whether the first seven are
/// affinely independent beyond round-off (R's six leading diagonal entries above
/// 1e-9 of `scale`).
fn pivot_order(points: &DMatrix<f64>, scale: f64) -> (Vec<usize>, bool) {
    let m = points.ncols();
    let mean = points.column_mean();
    let base = (0..m)
        .max_by(|&a, &b| {
            (points.column(a) - &mean)
                .norm_squared()
                .total_cmp(&(points.column(b) - &mean).norm_squared())
        })
        .expect("m >= 7");
    let others: Vec<usize> = (0..m).filter(|&i| i != base).collect();
    let diffs = DMatrix::from_fn(6, others.len(), |r, c| {
        points[(r, others[c])] - points[(r, base)]
    });
    let qr = nalgebra::linalg::ColPivQR::new(diffs);
    let r = qr.r();
    let independent = (0..6).all(|k| r[(k, k)].abs() > 1e-9 * scale);
    // The permutation applied to the column indices gives the pivot order.
    let mut order = nalgebra::RowDVector::from_iterator(others.len(), 0..others.len());
    qr.p().permute_columns(&mut order);
    let mut all = Vec::with_capacity(m);
    all.push(base);
    all.extend(order.iter().map(|&k| others[k]));
    (all, independent)
}

/// Floating-point predicates with an absolute tolerance.
struct FloatKernel<'a> {
    points: &'a DMatrix<f64>,
    /// The centroid of the initial simplex.
    interior: Vector6<f64>,
    tol: f64,
}

impl FloatKernel<'_> {
    fn col(&self, i: usize) -> Vector6<f64> {
        self.points.fixed_view::<6, 1>(0, i).into_owned()
    }
}

impl Kernel for FloatKernel<'_> {
    /// Outward unit normal and offset: `n·x = off` on the plane, `off` the
    /// origin's signed distance below it.
    type Plane = (Vector6<f64>, f64);

    fn plane(&self, v: &[usize; 6]) -> Option<(Vector6<f64>, f64)> {
        let apex = self.col(v[5]);
        // Q's sixth column is orthogonal to the five edge vectors (the zero column
        // only completes the square factorisation).
        let mut edges = Matrix6::zeros();
        for (k, &vk) in v[..5].iter().enumerate() {
            edges.set_column(k, &(self.col(vk) - apex));
        }
        let qr = QR::new(edges);
        let r = qr.r();
        let size = (0..5).map(|k| edges.column(k).amax()).fold(0.0, f64::max);
        if (0..5).any(|k| r[(k, k)].abs() <= 1e-10 * size) {
            return None;
        }
        let mut n: Vector6<f64> = qr.q().column(5).into_owned();
        let mut off = n.dot(&apex);
        let below = off - n.dot(&self.interior);
        if below.abs() <= self.tol {
            return None;
        }
        if below < 0.0 {
            n = -n;
            off = -off;
        }
        Some((n, off))
    }

    fn beyond(&self, (n, off): &(Vector6<f64>, f64), i: usize) -> bool {
        n.dot(&self.col(i)) - off > self.tol
    }

    fn farthest_beyond(&self, (n, off): &(Vector6<f64>, f64)) -> Option<usize> {
        let (p, h) = (0..self.points.ncols())
            .map(|i| (i, n.dot(&self.col(i))))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("m >= 7");
        (h - off > self.tol).then_some(p)
    }

    fn cmp(&self, a: &(Vector6<f64>, f64), b: &(Vector6<f64>, f64)) -> Ordering {
        a.1.total_cmp(&b.1)
    }

    fn origin_not_below(&self, plane: &(Vector6<f64>, f64)) -> bool {
        plane.1 <= self.tol
    }

    fn distance(&self, &(n, off): &(Vector6<f64>, f64)) -> (f64, Vector6<f64>) {
        (off, n)
    }
}

/// Exact predicates on big integers.
mod exact {
    use nalgebra::{DMatrix, Vector6};
    use num_bigint::{BigInt, Sign};
    use std::cmp::Ordering;

    type Point = [BigInt; 6];

    /// A hyperplane `n·x = off` with an integer (unnormalised) normal pointing
    /// away from the interior point.
    #[derive(Clone)]
    pub(super) struct Plane {
        n: Point,
        off: BigInt,
        /// `n·n`.
        nn: BigInt,
        /// `off²`.
        off2: BigInt,
    }

    /// The points as integers: `points[(r, i)] = pts[i][r] · 2^exp` exactly.
    pub(super) struct Kernel {
        pts: Vec<Point>,
        exp: i64,
        /// Seven times the centroid of the initial simplex (the sum of its points).
        interior7: Point,
    }

    /// `x = mantissa · 2^exponent` exactly, the mantissa odd (or zero).
    fn split(x: f64) -> (i64, i64) {
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as i64;
        let fraction = (bits & ((1 << 52) - 1)) as i64;
        let (mut m, mut e) = if biased == 0 {
            (fraction, -1074)
        } else {
            (fraction | (1 << 52), biased - 1075)
        };
        if m == 0 {
            return (0, 0);
        }
        let tz = m.trailing_zeros();
        m >>= tz;
        e += i64::from(tz);
        (if x < 0.0 { -m } else { m }, e)
    }

    fn zero() -> BigInt {
        BigInt::default()
    }

    fn dot(a: &Point, b: &Point) -> BigInt {
        let mut s = zero();
        for (x, y) in a.iter().zip(b) {
            if x.sign() != Sign::NoSign && y.sign() != Sign::NoSign {
                s += x * y;
            }
        }
        s
    }

    fn sub(a: &Point, b: &Point) -> Point {
        std::array::from_fn(|r| &a[r] - &b[r])
    }

    /// `|x| ≈ m · 2^e` (m below 2⁶⁴, relative error below 2⁻⁵²).
    fn approx(x: &BigInt) -> (f64, i64) {
        let mag = x.magnitude();
        let shift = mag.bits().saturating_sub(64);
        let top = (mag >> shift).iter_u64_digits().next().unwrap_or(0);
        (top as f64, shift as i64)
    }

    /// `x · 2^e` without overflow or underflow in between.
    fn ldexp(mut x: f64, mut e: i64) -> f64 {
        while e > 1000 && x.is_finite() && x != 0.0 {
            x *= 2f64.powi(1000);
            e -= 1000;
        }
        while e < -1000 && x.is_finite() && x != 0.0 {
            x *= 2f64.powi(-1000);
            e += 1000;
        }
        x * 2f64.powi(e.clamp(-1100, 1100) as i32)
    }

    impl Kernel {
        pub(super) fn new(points: &DMatrix<f64>) -> Kernel {
            let parts: Vec<(i64, i64)> = points.iter().map(|&x| split(x)).collect();
            let exp = parts
                .iter()
                .filter(|p| p.0 != 0)
                .map(|p| p.1)
                .min()
                .unwrap_or(0);
            let int = |(m, e): (i64, i64)| BigInt::from(m) << (e - exp) as usize;
            let pts = (0..points.ncols())
                .map(|i| std::array::from_fn(|r| int(parts[i * 6 + r])))
                .collect();
            Kernel {
                pts,
                exp,
                interior7: std::array::from_fn(|_| zero()),
            }
        }

        /// Seven affinely independent points, taken greedily in `order` (exact
        /// elimination of their differences to the first), or `None` when the
        /// points are flat. Sets the interior point to their centroid.
        pub(super) fn simplex(&mut self, order: &[usize]) -> Option<[usize; 7]> {
            let base = order[0];
            let mut chosen = vec![base];
            // Echelon rows: (pivot column, row), zero at every earlier pivot.
            let mut rows: Vec<(usize, Point)> = Vec::new();
            for &i in &order[1..] {
                let mut d = sub(&self.pts[i], &self.pts[base]);
                for (c, row) in &rows {
                    if d[*c].sign() != Sign::NoSign {
                        let (a, b) = (row[*c].clone(), d[*c].clone());
                        d = std::array::from_fn(|r| &a * &d[r] - &b * &row[r]);
                    }
                }
                if let Some(c) = d.iter().position(|x| x.sign() != Sign::NoSign) {
                    rows.push((c, d));
                    chosen.push(i);
                    if chosen.len() == 7 {
                        break;
                    }
                }
            }
            if chosen.len() < 7 {
                return None;
            }
            let mut s = [0; 7];
            s.copy_from_slice(&chosen);
            self.interior7 = std::array::from_fn(|r| s.iter().map(|&i| &self.pts[i][r]).sum());
            Some(s)
        }
    }

    /// The normal of the hyperplane through `apex` and `apex + eₖ`: the cofactors
    /// of the 5 × 6 matrix of the edges, so that `n·x = det [x; e₁; …; e₅]`. The
    /// minors of the first k rows are built from those of the first k − 1
    /// (Laplace expansion along the last row), indexed by their column sets.
    fn normal(e: &[Point; 5]) -> Point {
        let mut minors: Vec<BigInt> = vec![zero(); 64];
        for (c, x) in e[0].iter().enumerate() {
            minors[1 << c] = x.clone();
        }
        for (k, row) in e.iter().enumerate().skip(1) {
            for mask in 0u32..64 {
                if mask.count_ones() as usize != k + 1 {
                    continue;
                }
                let mut sum = zero();
                for (j, c) in (0..6).filter(|c| mask >> c & 1 == 1).enumerate() {
                    let minor = &minors[(mask & !(1 << c)) as usize];
                    if row[c].sign() == Sign::NoSign || minor.sign() == Sign::NoSign {
                        continue;
                    }
                    let term = &row[c] * minor;
                    if (k + j) % 2 == 0 {
                        sum += term;
                    } else {
                        sum -= term;
                    }
                }
                minors[mask as usize] = sum;
            }
        }
        std::array::from_fn(|i| {
            let minor = &minors[(63 & !(1 << i)) as usize];
            if i % 2 == 0 {
                minor.clone()
            } else {
                -minor
            }
        })
    }

    impl super::Kernel for Kernel {
        type Plane = Plane;

        fn plane(&self, v: &[usize; 6]) -> Option<Plane> {
            let apex = &self.pts[v[5]];
            let edges: [Point; 5] = std::array::from_fn(|k| sub(&self.pts[v[k]], apex));
            let mut n = normal(&edges);
            let mut off = dot(&n, apex);
            // 7 (off − n·c) for the centroid c.
            let below = BigInt::from(7) * &off - dot(&n, &self.interior7);
            match below.sign() {
                // Dependent points (n = 0) or a plane through the interior point.
                Sign::NoSign => return None,
                Sign::Minus => {
                    n = std::array::from_fn(|r| -&n[r]);
                    off = -off;
                }
                Sign::Plus => {}
            }
            let nn = dot(&n, &n);
            let off2 = &off * &off;
            Some(Plane { n, off, nn, off2 })
        }

        fn beyond(&self, plane: &Plane, i: usize) -> bool {
            dot(&plane.n, &self.pts[i]) > plane.off
        }

        fn farthest_beyond(&self, plane: &Plane) -> Option<usize> {
            let mut best: Option<(usize, BigInt)> = None;
            for (i, p) in self.pts.iter().enumerate() {
                let h = dot(&plane.n, p);
                if best.as_ref().is_none_or(|b| h > b.1) {
                    best = Some((i, h));
                }
            }
            best.filter(|b| b.1 > plane.off).map(|b| b.0)
        }

        fn cmp(&self, a: &Plane, b: &Plane) -> Ordering {
            // off/√nn against off'/√nn': by sign, then by the squares.
            let (sa, sb) = (a.off.sign(), b.off.sign());
            if sa != sb {
                return sa.cmp(&sb);
            }
            let by_square = (&a.off2 * &b.nn).cmp(&(&b.off2 * &a.nn));
            match sa {
                Sign::Plus => by_square,
                Sign::Minus => by_square.reverse(),
                Sign::NoSign => Ordering::Equal,
            }
        }

        fn origin_not_below(&self, plane: &Plane) -> bool {
            plane.off.sign() != Sign::Plus
        }

        fn distance(&self, plane: &Plane) -> (f64, Vector6<f64>) {
            // off/√nn in the integer coordinates, times 2^exp.
            let (mo, eo) = approx(&plane.off);
            let (mut mn, mut en) = approx(&plane.nn);
            if en % 2 != 0 {
                mn *= 2.0;
                en -= 1;
            }
            let sign = if plane.off.sign() == Sign::Minus {
                -1.0
            } else {
                1.0
            };
            let distance = sign * ldexp(mo / mn.sqrt(), eo - en / 2 + self.exp);
            let parts: Vec<(f64, i64)> = plane.n.iter().map(approx).collect();
            let top = parts.iter().map(|p| p.1).max().unwrap_or(0);
            let mut normal = Vector6::from_fn(|r, _| {
                let s = if plane.n[r].sign() == Sign::Minus {
                    -1.0
                } else {
                    1.0
                };
                s * ldexp(parts[r].0, parts[r].1 - top)
            });
            normal.normalize_mut();
            (distance, normal)
        }
    }
}
