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
//! search builds a few hundred. Round-off that would make `Q` inconsistent (a
//! horizon that does not close, a facet through the interior point) is detected and
//! reported as [`HullDistance::Undecided`], so the caller falls back to a full hull.

use nalgebra::{DMatrix, Matrix6, Vector6, QR};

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
    NotInside,
    /// The point set is flat or round-off made the polytope inconsistent: use a
    /// full hull.
    Undecided,
}

/// One facet of the search polytope: a 5-simplex of point indices.
#[derive(Clone)]
struct Facet {
    /// Point indices.
    v: [usize; 6],
    /// `nb[k]`: the facet across the ridge opposite `v[k]`.
    nb: [usize; 6],
    /// Outward unit normal.
    n: Vector6<f64>,
    /// Plane offset: `n·x = off` on the facet, the origin's signed distance below it.
    off: f64,
    alive: bool,
}

/// Relative tolerance: of the support gap that counts as convergence, of the
/// distance beyond a facet that counts as seeing it, in units of the largest
/// coordinate: far below what Qhull's joggle moves its facets by (up to 1e-9 of
/// the largest coordinate in tests/hull_distance.rs).
const TOL: f64 = 1e-12;

/// The distance from the origin to the boundary of the convex hull of the columns
/// of `points` (6 × m, m ≥ 7). See the [module documentation](self).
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
    let tol = TOL * scale;
    let col = |i: usize| -> Vector6<f64> { points.fixed_view::<6, 1>(0, i).into_owned() };

    let Some(simplex) = initial_simplex(points, scale) else {
        return HullDistance::Undecided;
    };
    // An interior point of every later polytope (they all contain the simplex):
    // it orients the facets.
    let interior = simplex.iter().map(|&i| col(i)).sum::<Vector6<f64>>() / 7.0;
    let mut used = vec![false; m];
    let mut facets: Vec<Facet> = Vec::with_capacity(512);
    for k in 0..7 {
        let mut v = [0; 6];
        let mut nb = [0; 6];
        for (slot, j) in (0..7).filter(|&j| j != k).enumerate() {
            v[slot] = simplex[j];
            // The facet omitting simplex[j] shares every vertex but simplex[j].
            nb[slot] = j;
        }
        let Some((n, off)) = plane(&v, &col, &interior, tol) else {
            return HullDistance::Undecided;
        };
        facets.push(Facet {
            v,
            nb,
            n,
            off,
            alive: true,
        });
        used[simplex[k]] = true;
    }
    let mut vertices = 7;
    let mut visible: Vec<usize> = Vec::new();
    let mut stack: Vec<usize> = Vec::new();
    let mut seen: Vec<bool> = Vec::new();
    // (sorted 4 shared ridge vertices, facet, slot) of each new facet's side ridges.
    let mut sides: Vec<([usize; 4], usize, usize)> = Vec::new();

    // Each step adds one point, so m steps bound the search.
    for _ in 0..=m {
        let (f, facet) = match facets
            .iter()
            .enumerate()
            .filter(|(_, f)| f.alive)
            .min_by(|a, b| a.1.off.total_cmp(&b.1.off))
        {
            Some((i, f)) => (i, f.clone()),
            None => return HullDistance::Undecided,
        };
        let (p, h) = (0..m)
            .map(|i| (i, facet.n.dot(&col(i))))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("m >= 7");
        if h - facet.off <= tol {
            // `facet` supports P.
            if facet.off <= tol {
                // A plane through or in front of the origin with every point below.
                return HullDistance::NotInside;
            }
            return HullDistance::Inside {
                distance: facet.off,
                normal: facet.n,
                facets: facets.iter().filter(|f| f.alive).count(),
                vertices,
            };
        }
        if used[p] {
            // A vertex of Q beyond one of Q's facets: round-off broke convexity.
            return HullDistance::Undecided;
        }
        let q = col(p);

        // The facets `q` sees: connected, found from `f` across ridges.
        seen.clear();
        seen.resize(facets.len(), false);
        visible.clear();
        stack.clear();
        stack.push(f);
        seen[f] = true;
        while let Some(g) = stack.pop() {
            visible.push(g);
            for &h in &facets[g].nb {
                if !seen[h] && facets[h].n.dot(&q) - facets[h].off > tol {
                    seen[h] = true;
                    stack.push(h);
                }
            }
        }

        // A cone from `q` over the horizon: each ridge between a visible and a
        // hidden facet spans a new facet with `q`.
        let first_new = facets.len();
        sides.clear();
        for &g in &visible {
            for k in 0..6 {
                let h = facets[g].nb[k];
                if seen[h] {
                    // Marked facets are the visible ones.
                    continue;
                }
                let mut v = [p; 6];
                let mut slot = 0;
                for (j, &vj) in facets[g].v.iter().enumerate() {
                    if j != k {
                        v[slot] = vj;
                        slot += 1;
                    }
                }
                let Some((n, off)) = plane(&v, &col, &interior, tol) else {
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
                    n,
                    off,
                    alive: true,
                });
                for j in 0..5 {
                    let mut key = [0; 4];
                    let mut s = 0;
                    for (i, &vi) in v[..5].iter().enumerate() {
                        if i != j {
                            key[s] = vi;
                            s += 1;
                        }
                    }
                    key.sort_unstable();
                    sides.push((key, id, j));
                }
            }
        }
        // New facets meet in pairs along ridges through `q`: each key exactly twice.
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
/// flat: the point farthest from the mean and six more picked by a column-pivoted
/// QR of the differences to it (nalgebra pivots on the largest remaining entry, a
/// greedy choice for a well-shaped simplex).
fn initial_simplex(points: &DMatrix<f64>, scale: f64) -> Option<[usize; 7]> {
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
    if (0..6).any(|k| r[(k, k)].abs() <= 1e-9 * scale) {
        return None;
    }
    // The permutation applied to the column indices gives the pivot order.
    let mut order = nalgebra::RowDVector::from_iterator(others.len(), 0..others.len());
    qr.p().permute_columns(&mut order);
    let mut s = [base; 7];
    for k in 0..6 {
        s[k + 1] = others[order[k]];
    }
    Some(s)
}

/// The plane through six points: outward unit normal (away from `interior`) and
/// offset, or `None` when the points are (nearly) affinely dependent or the plane
/// passes (nearly) through `interior`.
fn plane(
    v: &[usize; 6],
    col: &impl Fn(usize) -> Vector6<f64>,
    interior: &Vector6<f64>,
    tol: f64,
) -> Option<(Vector6<f64>, f64)> {
    let apex = col(v[5]);
    // Q's sixth column is orthogonal to the five edge vectors (the zero column
    // only completes the square factorisation).
    let mut edges = Matrix6::zeros();
    for (k, &vk) in v[..5].iter().enumerate() {
        edges.set_column(k, &(col(vk) - apex));
    }
    let qr = QR::new(edges);
    let r = qr.r();
    let size = (0..5).map(|k| edges.column(k).amax()).fold(0.0, f64::max);
    if (0..5).any(|k| r[(k, k)].abs() <= 1e-10 * size) {
        return None;
    }
    let mut n: Vector6<f64> = qr.q().column(5).into_owned();
    let mut off = n.dot(&apex);
    let below = off - n.dot(interior);
    if below.abs() <= tol {
        return None;
    }
    if below < 0.0 {
        n = -n;
        off = -off;
    }
    Some((n, off))
}
