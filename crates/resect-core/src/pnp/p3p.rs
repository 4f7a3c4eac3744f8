//! Lambda Twist P3P: M. Persson, K. Nordberg, "Lambda Twist: An Accurate Fast Robust Perspective Three Point
//! (P3P) Solver", ECCV 2018. Background on the P3P problem and its up to four solutions: X.-S. Gao, X.-R. Hou,
//! J. Tang, H.-F. Cheng, "Complete solution classification for the perspective-three-point problem", IEEE TPAMI
//! 25(8), 2003.
//!
//! Three world points `x_i` seen along unit bearings `y_i` at depths `lambda_i` keep their distances:
//! `|lambda_i y_i - lambda_j y_j|^2 = a_ij = |x_i - x_j|^2`, i.e. `Lambda^T M_ij Lambda = a_ij` with
//! `M_ij` built from `b_ij = y_i . y_j`. Eliminating the right-hand sides gives two homogeneous conics
//! `D1 = a23 M12 - a12 M23`, `D2 = a23 M13 - a13 M23` with `Lambda^T D1 Lambda = Lambda^T D2 Lambda = 0`.
//! The paper's steps:
//! 1. A degenerate member `D0 = D1 + gamma D2` of their pencil: `gamma` is a real root of the cubic
//!    `det(D1 + gamma D2) = 0`. One root suffices; it must make `D0` a pair of real lines (eigenvalues of
//!    opposite signs beside the zero one). When the cubic has three real roots we take the one whose `D0` is the
//!    most clearly such a pair (the most negative second invariant relative to its norm). When `|det D2|` is
//!    smaller than `|det D1|` the reversed pencil `mu D1 + D2` is solved instead, so that the leading coefficient
//!    never vanishes.
//! 2. The eigen-decomposition of `D0 = sigma_p e_p e_p^T + sigma_m e_m e_m^T` with the known zero eigenvalue
//!    (its eigenvector `e_0` is a column of the adjugate), so `D0 = 0` splits into the two planes
//!    `e_p . Lambda = +- s e_m . Lambda`, `s = sqrt(-sigma_m / sigma_p)`.
//! 3. On each plane `Lambda = alpha e_0 + beta (e_m +- s e_p)` (the paper's substitution, written homogeneously
//!    so that no coordinate has to be divided by), `Lambda^T D Lambda = 0` for `D` one of the original conics is
//!    a quadratic in `alpha : beta`; its real roots give the directions of `Lambda`, the distances give the scale,
//!    and only all-positive depths are kept.
//! 4. A few Gauss-Newton steps on the three distance equations polish the depths.
//! 5. The rotation from the three point pairs: the paper's closed form is `R = Y X^-1` with
//!    `X = [x1 - x2, x1 - x3, (x1 - x2) x (x1 - x3)]` and `Y` the same of the camera-frame points `lambda_i y_i`.
//!    We map the orthonormal triad of `X` (the first column, the normal, and their cross product) onto that of `Y`, the same
//!    rotation for exact depths, but a rotation to rounding even for thin triangles, where `X^-1` amplifies the
//!    depth errors. `t` maps the world centroid onto the camera one.
//!
//! The solver allocates nothing: the poses come back in a fixed-capacity [`PoseSet`]. Degenerate triples
//! (coincident or collinear points, coincident bearings) give no pose; nothing here panics or returns NaN.
//!
//! [`p3p_many`] is the `Method::P3p` solver for more than three points: it solves on a few well-spread triples
//! and ranks every solution by the angular cost over all points.

use super::geometry::bearing_cost;
use crate::pose::{rotation_angle, Pose};
use crate::rng::Rng;
use nalgebra::{Matrix3, Vector3};

/// The most poses a P3P problem has.
pub const MAX_P3P_SOLUTIONS: usize = 4;

/// A set of at most [`MAX_P3P_SOLUTIONS`] poses on the stack (the minimal solver's output).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSet {
    poses: [Pose; MAX_P3P_SOLUTIONS],
    len: usize,
}

impl Default for PoseSet {
    fn default() -> Self {
        Self {
            poses: [Pose::identity(); MAX_P3P_SOLUTIONS],
            len: 0,
        }
    }
}

impl PoseSet {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a pose; `false` (and nothing added) when the set is full.
    pub fn push(&mut self, pose: Pose) -> bool {
        if self.len == MAX_P3P_SOLUTIONS {
            return false;
        }
        self.poses[self.len] = pose;
        self.len += 1;
        true
    }

    /// The poses.
    pub fn as_slice(&self) -> &[Pose] {
        &self.poses[..self.len]
    }
}

impl std::ops::Deref for PoseSet {
    type Target = [Pose];
    fn deref(&self) -> &[Pose] {
        self.as_slice()
    }
}

impl IntoIterator for PoseSet {
    type Item = Pose;
    type IntoIter = std::iter::Take<std::array::IntoIter<Pose, MAX_P3P_SOLUTIONS>>;
    fn into_iter(self) -> Self::IntoIter {
        self.poses.into_iter().take(self.len)
    }
}

impl<'a> IntoIterator for &'a PoseSet {
    type Item = &'a Pose;
    type IntoIter = std::slice::Iter<'a, Pose>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

/// A triangle whose doubled area is below this fraction of its longest squared side counts as collinear.
const COLLINEAR_AREA_RATIO: f64 = 1e-9;
/// Bearings whose angle (sine) is below this are the same direction.
const COINCIDENT_BEARING_SINE: f64 = 1e-10;
/// Gauss-Newton steps on the depths (exact data converges quadratically; two or three usually suffice).
const DEPTH_GN_STEPS: usize = 5;
/// Depth solutions whose distance residuals stay above this fraction of the largest distance are spurious.
const DEPTH_RESIDUAL_RATIO: f64 = 1e-6;

/// Every real P3P pose (0 to 4) of three world points and their bearings (camera frame, any positive length).
pub fn p3p(points: &[Vector3<f64>; 3], bearings: &[Vector3<f64>; 3]) -> PoseSet {
    let mut out = PoseSet::new();
    let Some(y) = unit_bearings(bearings) else {
        return out;
    };
    let (d12, d13, d23) = (
        points[0] - points[1],
        points[0] - points[2],
        points[1] - points[2],
    );
    let (a12, a13, a23) = (d12.norm_squared(), d13.norm_squared(), d23.norm_squared());
    let a_max = a12.max(a13).max(a23);
    let normal = d12.cross(&d13);
    if !(a_max.is_finite() && normal.norm() > COLLINEAR_AREA_RATIO * a_max) {
        return out;
    }
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        if y[i].cross(&y[j]).norm() < COINCIDENT_BEARING_SINE || y[i].dot(&y[j]) < -1.0 + 1e-20 {
            return out;
        }
    }
    // Work on distances relative to the largest; depths scale back by sqrt(a_max).
    let a = [a12 / a_max, a13 / a_max, a23 / a_max];
    let b = [y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2])];
    let Some(frame_w) = triad(&d12, &d13) else {
        return out;
    };
    let (d1, d2) = conics(&a, &b);
    let Some(d0) = degenerate_member(&d1, &d2) else {
        return out;
    };
    let Some((e0, ep, em, s)) = line_pair(&d0) else {
        return out;
    };
    let centroid_w = (points[0] + points[1] + points[2]) / 3.0;
    let scale = a_max.sqrt();
    for sign in [1.0, -1.0] {
        let w = (em + ep * (sign * s)).normalize();
        for dir in directions_on_line(&e0, &w, &d1, &d2) {
            let Some(lambda) = depths_from_direction(&dir, &y, &a) else {
                continue;
            };
            let lambda = polish_depths(lambda, &a, &b);
            if !depths_acceptable(&lambda, &a, &b) {
                continue;
            }
            let pc = [
                y[0] * (lambda[0] * scale),
                y[1] * (lambda[1] * scale),
                y[2] * (lambda[2] * scale),
            ];
            let Some(frame_c) = triad(&(pc[0] - pc[1]), &(pc[0] - pc[2])) else {
                continue;
            };
            let r = frame_c * frame_w.transpose();
            let centroid_c = (pc[0] + pc[1] + pc[2]) / 3.0;
            let pose = Pose::new(r, centroid_c - r * centroid_w);
            if pose
                .rotation
                .iter()
                .chain(pose.translation.iter())
                .all(|v| v.is_finite())
            {
                out.push(pose);
            }
        }
    }
    out
}

/// The orthonormal frame (columns) of two edge vectors: the first edge, the normal to both crossed with it, the
/// normal. Mapping the world triad onto the camera triad is the paper's `R = Y X^-1` in exact arithmetic,
/// but stays a rotation to rounding when the triangle is thin.
fn triad(e1: &Vector3<f64>, e2: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let u1 = e1.try_normalize(0.0)?;
    let n = e1.cross(e2).try_normalize(0.0)?;
    // The cross product of nearly parallel edges carries a component along them; remove it.
    let u3 = (n - u1 * u1.dot(&n)).try_normalize(0.0)?;
    let u2 = u3.cross(&u1);
    Some(Matrix3::from_columns(&[u1, u2, u3]))
}

/// The bearings scaled to unit length; `None` for a zero or non-finite one.
fn unit_bearings(bearings: &[Vector3<f64>; 3]) -> Option<[Vector3<f64>; 3]> {
    let mut y = *bearings;
    for v in &mut y {
        let n = v.norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        *v /= n;
    }
    Some(y)
}

/// The conics `D1 = a23 M12 - a12 M23` and `D2 = a23 M13 - a13 M23` (`a = [a12, a13, a23]`,
/// `b = [b12, b13, b23]`).
fn conics(a: &[f64; 3], b: &[f64; 3]) -> (Matrix3<f64>, Matrix3<f64>) {
    let [a12, a13, a23] = *a;
    let [b12, b13, b23] = *b;
    let m12 = Matrix3::new(1.0, -b12, 0.0, -b12, 1.0, 0.0, 0.0, 0.0, 0.0);
    let m13 = Matrix3::new(1.0, 0.0, -b13, 0.0, 0.0, 0.0, -b13, 0.0, 1.0);
    let m23 = Matrix3::new(0.0, 0.0, 0.0, 0.0, 1.0, -b23, 0.0, -b23, 1.0);
    (m12 * a23 - m23 * a12, m13 * a23 - m23 * a13)
}

/// The adjugate of a 3x3 matrix (`m adj(m) = det(m) I`).
fn adjugate(m: &Matrix3<f64>) -> Matrix3<f64> {
    let (r0, r1, r2) = (
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    );
    Matrix3::from_columns(&[r1.cross(&r2), r2.cross(&r0), r0.cross(&r1)])
}

/// `trace(a b)`.
fn trace_of_product(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    a.component_mul(&b.transpose()).sum()
}

/// A real degenerate member of the pencil of `d1` and `d2` that is a pair of real lines (step 1).
fn degenerate_member(d1: &Matrix3<f64>, d2: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    // det(d1 + g d2) = c3 g^3 + c2 g^2 + c1 g + c0.
    let c3 = d2.determinant();
    let c2 = trace_of_product(&adjugate(d2), d1);
    let c1 = trace_of_product(&adjugate(d1), d2);
    let c0 = d1.determinant();
    let reversed = c0.abs() > c3.abs();
    let (roots, count) = if reversed {
        real_cubic_roots(c0, c1, c2, c3)
    } else {
        real_cubic_roots(c3, c2, c1, c0)
    };
    let mut best: Option<(f64, Matrix3<f64>)> = None;
    for &root in &roots[..count] {
        let d0 = if reversed {
            d1 * root + d2
        } else {
            d1 + d2 * root
        };
        let norm2 = d0.norm_squared();
        if !(norm2 > 0.0 && norm2.is_finite()) {
            continue;
        }
        // The second invariant (sum of principal 2x2 minors) is sigma_p sigma_m for a rank-2 matrix.
        let score = -adjugate(&d0).trace() / norm2;
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, d0));
        }
    }
    best.map(|(_, d0)| d0)
}

/// The real roots of `c3 x^3 + c2 x^2 + c1 x + c0` (`|c3| >= |c0|` expected), each polished by Newton steps.
fn real_cubic_roots(c3: f64, c2: f64, c1: f64, c0: f64) -> ([f64; 3], usize) {
    let mut roots = [0.0; 3];
    if !(c3 != 0.0 && c3.is_finite()) {
        // Then c0 = 0 as well and 0 is a root (the first conic is itself degenerate).
        return (roots, 1);
    }
    let (b, c, d) = (c2 / c3, c1 / c3, c0 / c3);
    // Depressed cubic t^3 + p t + q with x = t - b / 3.
    let shift = b / 3.0;
    let p = c - b * shift;
    let q = d - c * shift + 2.0 * shift * shift * shift;
    let disc = (q / 2.0).powi(2) + (p / 3.0).powi(3);
    let mut count;
    if disc > 0.0 {
        // One real root (Cardano, with the cancellation-free sign choice).
        let sq = disc.sqrt();
        let u = (-q / 2.0 - sq.copysign(q)).cbrt();
        let t = if u != 0.0 { u - p / (3.0 * u) } else { 0.0 };
        roots[0] = t - shift;
        count = 1;
    } else {
        // Three real roots (trigonometric form); p <= 0 here.
        let m = 2.0 * (-p / 3.0).max(0.0).sqrt();
        if m == 0.0 {
            roots[0] = -shift;
            count = 1;
        } else {
            let arg = (3.0 * q / (p * m)).clamp(-1.0, 1.0);
            let theta = arg.acos() / 3.0;
            for k in 0..3 {
                roots[k] = m * (theta - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos() - shift;
            }
            count = 3;
        }
    }
    for r in &mut roots[..count] {
        for _ in 0..2 {
            let f = ((*r + b) * *r + c) * *r + d;
            let df = (3.0 * *r + 2.0 * b) * *r + c;
            if df != 0.0 && df.is_finite() {
                let step = f / df;
                if step.is_finite() {
                    *r -= step;
                }
            }
        }
    }
    count = roots[..count]
        .iter()
        .filter(|r| r.is_finite())
        .count()
        .min(count);
    (roots, count)
}

/// `(e0, ep, em, s)` of a degenerate conic, see [`line_pair`].
type LinePair = (Vector3<f64>, Vector3<f64>, Vector3<f64>, f64);

/// The known-zero eigen-decomposition of a degenerate conic (step 2): the null vector `e0`, the eigenvectors
/// `ep`, `em` of the positive and the negative eigenvalue, and `s = sqrt(-sigma_m / sigma_p)`. `None` when `d0`
/// is not a pair of real lines.
fn line_pair(d0: &Matrix3<f64>) -> Option<LinePair> {
    let e0 = largest_column(&adjugate(d0))?;
    let tr = d0.trace();
    let m2 = adjugate(d0).trace();
    let disc = tr * tr - 4.0 * m2;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // The two non-zero eigenvalues, the larger in magnitude first (stable quadratic formula).
    let big = if tr >= 0.0 {
        0.5 * (tr + sq)
    } else {
        0.5 * (tr - sq)
    };
    if big == 0.0 {
        return None;
    }
    let small = m2 / big;
    let e_big = largest_column(&adjugate(&(d0 - Matrix3::identity() * big)))?;
    // Orthogonalize against e0 (exact in theory) and complete the frame.
    let e_big = (e_big - e0 * e0.dot(&e_big)).try_normalize(1e-300)?;
    let e_small = e0.cross(&e_big);
    let (sp, sm, ep, em) = if big > 0.0 {
        (big, small, e_big, e_small)
    } else {
        (small, big, e_small, e_big)
    };
    // A tangent pair (sigma_m = 0 up to rounding) still gives its double line.
    let ratio = -sm / sp;
    if sp.is_nan() || sp <= 0.0 || ratio < -1e-12 || !ratio.is_finite() {
        return None;
    }
    Some((e0, ep, em, ratio.max(0.0).sqrt()))
}

/// The normalized column of largest norm.
fn largest_column(m: &Matrix3<f64>) -> Option<Vector3<f64>> {
    let k = (0..3)
        .max_by(|&i, &j| {
            m.column(i)
                .norm_squared()
                .total_cmp(&m.column(j).norm_squared())
        })
        .unwrap_or(0);
    let c: Vector3<f64> = m.column(k).into();
    let n = c.norm();
    (n > 0.0 && n.is_finite()).then(|| c / n)
}

/// The directions `Lambda = alpha e0 + beta w` on one line where the original conics vanish (step 3): at most
/// two, from the homogeneous quadratic `A alpha^2 + 2 B alpha beta + C beta^2 = 0` of the conic (`d1` or `d2`)
/// that is the larger on this line.
fn directions_on_line(
    e0: &Vector3<f64>,
    w: &Vector3<f64>,
    d1: &Matrix3<f64>,
    d2: &Matrix3<f64>,
) -> impl Iterator<Item = Vector3<f64>> {
    let coeffs = |d: &Matrix3<f64>| (e0.dot(&(d * e0)), e0.dot(&(d * w)), w.dot(&(d * w)));
    let (f1, f2) = (coeffs(d1), coeffs(d2));
    let size = |f: (f64, f64, f64)| f.0 * f.0 + 2.0 * f.1 * f.1 + f.2 * f.2;
    let (qa, qb, qc) = if size(f1) >= size(f2) { f1 } else { f2 };
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    let mut dirs = [Vector3::zeros(); 2];
    let mut count = 0;
    if scale > 0.0 && scale.is_finite() {
        let (qa, qb, qc) = (qa / scale, qb / scale, qc / scale);
        let disc = qb * qb - qa * qc;
        // A slightly negative discriminant is a rounded double root.
        if disc >= -1e-12 {
            let q = -(qb + disc.max(0.0).sqrt().copysign(qb));
            let pairs: [(f64, f64); 2] = if q != 0.0 {
                [(q, qa), (qc, q)]
            } else if qa == 0.0 {
                [(1.0, 0.0), (1.0, 0.0)]
            } else {
                [(0.0, 1.0), (0.0, 1.0)]
            };
            let distinct = if q != 0.0 { 2 } else { 1 };
            for &(alpha, beta) in &pairs[..distinct] {
                dirs[count] = e0 * alpha + w * beta;
                count += 1;
            }
        }
    }
    dirs.into_iter().take(count)
}

/// Positive depths along a direction, scaled to the distances (`None` for mixed signs).
fn depths_from_direction(
    dir: &Vector3<f64>,
    y: &[Vector3<f64>; 3],
    a: &[f64; 3],
) -> Option<[f64; 3]> {
    let dir = if dir.sum() < 0.0 { -dir } else { *dir };
    let smallest = dir.min();
    if smallest.is_nan() || smallest <= 0.0 {
        return None;
    }
    let model = (y[0] * dir[0] - y[1] * dir[1]).norm_squared()
        + (y[0] * dir[0] - y[2] * dir[2]).norm_squared()
        + (y[1] * dir[1] - y[2] * dir[2]).norm_squared();
    let k = ((a[0] + a[1] + a[2]) / model).sqrt();
    k.is_finite().then(|| [dir[0] * k, dir[1] * k, dir[2] * k])
}

/// The residuals of the distance equations `lambda_i^2 + lambda_j^2 - 2 b_ij lambda_i lambda_j - a_ij`.
fn depth_residuals(l: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(
        l[0] * l[0] + l[1] * l[1] - 2.0 * b[0] * l[0] * l[1] - a[0],
        l[0] * l[0] + l[2] * l[2] - 2.0 * b[1] * l[0] * l[2] - a[1],
        l[1] * l[1] + l[2] * l[2] - 2.0 * b[2] * l[1] * l[2] - a[2],
    )
}

/// Gauss-Newton (here Newton: three equations, three unknowns) on the depths (step 4); a step is kept only when
/// it lowers the residual.
fn polish_depths(mut l: [f64; 3], a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    let mut r = depth_residuals(&l, a, b);
    for _ in 0..DEPTH_GN_STEPS {
        let rn = r.norm_squared();
        if rn < 1e-32 {
            break;
        }
        let j = Matrix3::new(
            2.0 * (l[0] - b[0] * l[1]),
            2.0 * (l[1] - b[0] * l[0]),
            0.0,
            2.0 * (l[0] - b[1] * l[2]),
            0.0,
            2.0 * (l[2] - b[1] * l[0]),
            0.0,
            2.0 * (l[1] - b[2] * l[2]),
            2.0 * (l[2] - b[2] * l[1]),
        );
        let Some(step) = j.lu().solve(&r) else {
            break;
        };
        let next = [l[0] - step[0], l[1] - step[1], l[2] - step[2]];
        let r_next = depth_residuals(&next, a, b);
        let rn_next = r_next.norm_squared();
        if rn_next.is_nan() || rn_next >= rn {
            break;
        }
        l = next;
        r = r_next;
    }
    l
}

/// Positive finite depths that satisfy the distance equations.
fn depths_acceptable(l: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> bool {
    l.iter().all(|v| *v > 0.0 && v.is_finite())
        && depth_residuals(l, a, b).amax() <= DEPTH_RESIDUAL_RATIO
}

/// Extra random triples tried by [`p3p_many`] beside the widest one.
const EXTRA_TRIPLES: usize = 4;

/// `Method::P3p`: with exactly three points every P3P pose; with more, the poses of the widest triple (largest
/// triangle, found greedily) and of a few seeded random triples, ranked by the angular cost over all points
/// (best first, duplicates removed).
pub fn p3p_many(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    let n = points.len();
    if n != bearings.len() || n < 3 {
        return Vec::new();
    }
    let triple_poses = |t: [usize; 3]| {
        p3p(
            &[points[t[0]], points[t[1]], points[t[2]]],
            &[bearings[t[0]], bearings[t[1]], bearings[t[2]]],
        )
    };
    if n == 3 {
        return triple_poses([0, 1, 2]).into_iter().collect();
    }
    let mut triples = vec![widest_triple(points)];
    let mut rng = Rng::new(0x9e37_79b9_7f4a_7c15 ^ n as u64);
    for _ in 0..EXTRA_TRIPLES {
        let i = rng.below(n);
        let j = (i + 1 + rng.below(n - 1)) % n;
        let mut k = rng.below(n);
        while k == i || k == j {
            k = (k + 1) % n;
        }
        triples.push([i, j, k]);
    }
    let mut ranked: Vec<(f64, Pose)> = triples
        .into_iter()
        .flat_map(triple_poses)
        .map(|p| (bearing_cost(&p, points, bearings), p))
        .filter(|(c, _)| c.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Pose> = Vec::with_capacity(ranked.len());
    for (_, pose) in ranked {
        let scale = 1.0 + pose.center().norm();
        if !out.iter().any(|q| {
            rotation_angle(&q.rotation, &pose.rotation) < 1e-9
                && (q.center() - pose.center()).norm() < 1e-9 * scale
        }) {
            out.push(pose);
        }
    }
    out
}

/// A triple of large area: the point farthest from the centroid, the point farthest from it, and the point
/// farthest from the line through both.
pub(crate) fn widest_triple(points: &[Vector3<f64>]) -> [usize; 3] {
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let farthest = |score: &dyn Fn(&Vector3<f64>) -> f64, skip: &[usize]| {
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, p) in points.iter().enumerate() {
            let s = score(p);
            if s > best.0 && !skip.contains(&i) {
                best = (s, i);
            }
        }
        best.1
    };
    let i = farthest(&|p| (p - centroid).norm_squared(), &[]);
    let j = farthest(&|p| (p - points[i]).norm_squared(), &[i]);
    let edge = points[j] - points[i];
    let k = farthest(&|p| edge.cross(&(p - points[i])).norm_squared(), &[i, j]);
    [i, j, k]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_roots_are_found() {
        // (x - 1)(x - 2)(x + 3) = x^3 - 7x + 6
        let (r, n) = real_cubic_roots(1.0, 0.0, -7.0, 6.0);
        assert_eq!(n, 3);
        let mut r = r;
        r.sort_by(f64::total_cmp);
        assert!(
            (r[0] + 3.0).abs() < 1e-14 && (r[1] - 1.0).abs() < 1e-14 && (r[2] - 2.0).abs() < 1e-14
        );
        // (x - 2)(x^2 + 1)
        let (r, n) = real_cubic_roots(2.0, -4.0, 2.0, -4.0);
        assert_eq!(n, 1);
        assert!((r[0] - 2.0).abs() < 1e-14);
    }

    #[test]
    fn pose_set_holds_at_most_four() {
        let mut s = PoseSet::new();
        assert!(s.is_empty());
        for _ in 0..4 {
            assert!(s.push(Pose::identity()));
        }
        assert!(!s.push(Pose::identity()));
        assert_eq!(s.len(), 4);
        assert_eq!(s.into_iter().count(), 4);
    }

    #[test]
    fn known_triple_is_solved() {
        let mut rng = Rng::new(11);
        let pose = Pose::new(rng.rotation(), Vector3::new(0.1, -0.2, 5.0));
        let pts = [
            Vector3::new(1.0, 0.0, 0.2),
            Vector3::new(-0.5, 0.8, 0.0),
            Vector3::new(-0.3, -0.9, -0.4),
        ];
        let world = pts.map(|p| pose.inverse().transform(&(p + Vector3::new(0.0, 0.0, 5.0))));
        let bearings = world.map(|x| pose.transform(&x).normalize());
        let set = p3p(&world, &bearings);
        assert!(!set.is_empty());
        assert!(set
            .iter()
            .any(|p| rotation_angle(&p.rotation, &pose.rotation) < 1e-10
                && (p.translation - pose.translation).norm() < 1e-9));
    }
}
