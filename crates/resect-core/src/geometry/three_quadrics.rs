//! The real intersection points of three quadrics in three unknowns (E3Q3): Z. Kukelova, J. Heller,
//! A. Fitzgibbon, "Efficient intersection of three quadrics and applications in computer vision", CVPR 2016.
//! Choosing the hidden variable by the conditioning of the eliminated block is the stabilization of L. Zhou,
//! J. Ye, M. Kaess, "A stable algebraic camera pose estimation for minimal configurations of 2D/3D point and line
//! correspondences", ACCV 2018.
//!
//! A quadric is stored by its ten coefficients in the order [`MONOMIALS`]:
//! `x^2, xy, xz, y^2, yz, z^2, x, y, z, 1`. Three generic quadrics meet in 8 points (Bezout), of which any
//! number may be real.
//!
//! One variable `h` is hidden (treated as a parameter); call the other two `u, v`. Each quadric reads
//! `a u^2 + b uv + c v^2 + (d h + e) u + (f h + g) v + (k h^2 + l h + m) = 0`, so when the constant block `A` of
//! the `u^2, uv, v^2` coefficients is invertible the three equations give
//! `[u^2, uv, v^2]^T = p(h) u + q(h) v + r(h)` with `p, q` linear and `r` quadratic in `h`. The monomials of
//! degree three and four can be reached in two ways each, and the normal forms must agree:
//! - `u (uv) - v (u^2) = 0` and `u (v^2) - v (uv) = 0`, reduced by the rules above, are linear in `u, v, 1`
//!   with coefficients of degrees 2, 2, 3 in `h`;
//! - `(u^2)(v^2) - (uv)^2 = 0`, reduced twice, is linear in `u, v, 1` with coefficients of degrees 3, 3, 4.
//!
//! So `M(h) [u, v, 1]^T = 0` with a 3x3 polynomial matrix `M`, whose determinant is a polynomial of degree 8 in
//! `h` vanishing at the hidden coordinate of every intersection point. Its real roots come from the Sturm
//! sequence ([`crate::geometry::sturm::real_roots`], on the stack); at each root `[u, v, 1]` is the null vector
//! of `M(h)` (the cross product of its two most independent rows) and Newton steps on the original three
//! equations polish the point: usually one, taken without evaluating the equations again once it is negligible
//! (below `FINAL_STEP` of the point: quadratic convergence leaves the square of that), at most three.
//!
//! Conditioning: the reduction divides by `A`, so the hidden variable is the one whose complementary block is
//! best conditioned, measured by `|det A|` of the quadrics scaled to unit coefficient norm (at most 1, for
//! orthonormal rows). When all three choices are poor (below `POOR_BLOCK`, which happens for special
//! structures such as quadrics without one of the squares), the same choice is made on the unknowns turned by a
//! fixed rotation `TURN_RVEC` (`[x, y, z] = R [x', y', z']`, axis and angle chosen far from the coordinate axes
//! and from the common rotations), and whichever frame has the better block is solved; the Newton steps are
//! always on the original equations. Degenerate systems (a block singular in both frames, a zero or non-finite
//! quadric, infinitely many common points) give no point. Two points whose hidden coordinates nearly agree are
//! the weak spot of any hidden-variable method: `M(h)` nearly has rank one there, its null vector mixes the two
//! and a point may be lost (on random systems with 8 real points, about 1 in 10^5 points is missed). Nothing
//! here allocates besides the returned points.
//!
//! Rotation problems meet E3Q3 through the Cayley parameters `q` of a rotation, `R = C(q) / (1 + |q|^2)` with
//! `C(q) = (1 - |q|^2) I + 2 [q]_x + 2 q q^T` (the rotation of the quaternion `(1, q)`, every rotation but the
//! half turns): a linear constraint `<G, R> = b` times `1 + |q|^2` is a quadric in `q`, [`cayley_quadric`].

use crate::geometry::{poly, sturm};
use crate::pose::matrix_from_rvec;
use nalgebra::{Matrix3, Vector3};

/// The order of a quadric's coefficients.
pub const MONOMIALS: [&str; 10] = ["x^2", "xy", "xz", "y^2", "yz", "z^2", "x", "y", "z", "1"];
/// The most points three quadrics meet in, unless they share a curve or a surface.
pub const MAX_INTERSECTIONS: usize = 8;
/// A block `|det A|` (quadrics of unit coefficient norm) below which the turned frame is tried as well.
const POOR_BLOCK: f64 = 1e-3;
/// A block this small is singular: no frame can use it.
const SINGULAR_BLOCK: f64 = 1e-14;
/// Newton steps on the original equations per point at most (each kept only while it lowers the residual).
const NEWTON_STEPS: usize = 3;
/// A Newton step below this fraction of the point's size is the last: the error after it is about its square.
const FINAL_STEP: f64 = 1e-9;
/// Polished points closer than this (relative to their size) are one.
const SAME_POINT: f64 = 1e-12;
/// After polishing, a point whose residual exceeds this (relative to the size of the terms) is no intersection:
/// a near-real complex pair reported as a tangent root, or a root the elimination lost.
const RESIDUAL_TOLERANCE: f64 = 1e-6;
/// The fixed rotation of the unknowns for systems whose every block is poor: its rotation vector (1 radian about
/// `(1, 2, 3) / sqrt(14)`), far from the coordinate axes and from the common rotations.
const TURN_RVEC: [f64; 3] = [
    0.267_261_241_912_424_4,
    0.534_522_483_824_848_8,
    0.801_783_725_737_273_2,
];

/// Coefficient indices of one choice of hidden variable, in the order
/// `u^2, uv, v^2, uh, u, vh, v, h^2, h, 1`, with the positions of `u, v, h` in `(x, y, z)`.
struct Split {
    index: [usize; 10],
    axes: [usize; 3],
}

const SPLITS: [Split; 3] = [
    // h = x: u = y, v = z.
    Split {
        index: [3, 4, 5, 1, 7, 2, 8, 0, 6, 9],
        axes: [1, 2, 0],
    },
    // h = y: u = x, v = z.
    Split {
        index: [0, 2, 5, 1, 6, 4, 8, 3, 7, 9],
        axes: [0, 2, 1],
    },
    // h = z: u = x, v = y.
    Split {
        index: [0, 1, 3, 2, 6, 4, 7, 5, 8, 9],
        axes: [0, 1, 2],
    },
];

/// The Cayley rotation `C(q) / (1 + |q|^2)` of `q` (the rotation of the quaternion `(1, q)`).
pub fn cayley_rotation(q: &[f64; 3]) -> Matrix3<f64> {
    let [x, y, z] = *q;
    let (xx, yy, zz) = (x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let s = 1.0 / (1.0 + xx + yy + zz);
    Matrix3::new(
        1.0 + xx - yy - zz,
        2.0 * (xy - z),
        2.0 * (xz + y),
        2.0 * (xy + z),
        1.0 - xx + yy - zz,
        2.0 * (yz - x),
        2.0 * (xz - y),
        2.0 * (yz + x),
        1.0 - xx - yy + zz,
    ) * s
}

/// The linear constraint `<G, R> = b` (`sum G_ij R_ij`) on the rotation `R` of the Cayley parameters `q`,
/// multiplied by `1 + |q|^2`: `(1 - |q|^2) tr G + 2 <G, [q]_x> + 2 q^T G q - b (1 + |q|^2) = 0`, a quadric in
/// `q` (order [`MONOMIALS`]).
pub fn cayley_quadric(g: &Matrix3<f64>, b: f64) -> [f64; 10] {
    let diagonal = g.trace() + b;
    [
        2.0 * g[(0, 0)] - diagonal,
        2.0 * (g[(0, 1)] + g[(1, 0)]),
        2.0 * (g[(0, 2)] + g[(2, 0)]),
        2.0 * g[(1, 1)] - diagonal,
        2.0 * (g[(1, 2)] + g[(2, 1)]),
        2.0 * g[(2, 2)] - diagonal,
        2.0 * (g[(2, 1)] - g[(1, 2)]),
        2.0 * (g[(0, 2)] - g[(2, 0)]),
        2.0 * (g[(1, 0)] - g[(0, 1)]),
        g.trace() - b,
    ]
}

/// Every real common point `[x, y, z]` of the three quadrics (coefficients in the order [`MONOMIALS`]), at most
/// [`MAX_INTERSECTIONS`]; empty for a degenerate system (see the module documentation).
pub fn intersect_three_quadrics(coeffs: &[[f64; 10]; 3]) -> Vec<[f64; 3]> {
    let Some(q) = unit_norm(coeffs) else {
        return Vec::new();
    };
    let (split, score) = best_split(&q);
    let (frame, split) = if score >= POOR_BLOCK {
        (None, split)
    } else {
        let turned = turned(&q);
        let (turned_split, turned_score) = best_split(&turned);
        if turned_score > score {
            (Some(turned), turned_split)
        } else {
            (None, split)
        }
    };
    let system = frame.as_ref().unwrap_or(&q);
    if block_det(system, &SPLITS[split]).abs() < SINGULAR_BLOCK {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(MAX_INTERSECTIONS);
    for point in hidden_variable_points(system, &SPLITS[split]) {
        let point = if frame.is_some() {
            unturn(&point)
        } else {
            point
        };
        if let Some(p) = polish(&q, point) {
            // Newton's method may take two starts to one point.
            let size = p.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            let seen = out
                .iter()
                .any(|o: &[f64; 3]| (0..3).all(|k| (o[k] - p[k]).abs() <= SAME_POINT * size));
            if !seen {
                out.push(p);
            }
        }
    }
    out
}

/// The quadrics scaled to unit coefficient norm; `None` when one is zero or not finite.
fn unit_norm(coeffs: &[[f64; 10]; 3]) -> Option<[[f64; 10]; 3]> {
    let mut q = *coeffs;
    for row in &mut q {
        let largest = row.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        if !(largest > 0.0 && largest.is_finite()) {
            return None;
        }
        let inv_largest = 1.0 / largest;
        let norm = row
            .iter()
            .map(|c| (c * inv_largest).powi(2))
            .sum::<f64>()
            .sqrt()
            * largest;
        let inv_norm = 1.0 / norm;
        row.iter_mut().for_each(|c| *c *= inv_norm);
    }
    Some(q)
}

/// `det A` of one split: the `u^2, uv, v^2` coefficients of the three quadrics.
fn block_det(q: &[[f64; 10]; 3], split: &Split) -> f64 {
    block(q, split).determinant()
}

fn block(q: &[[f64; 10]; 3], split: &Split) -> Matrix3<f64> {
    let [i, j, k] = [split.index[0], split.index[1], split.index[2]];
    Matrix3::new(
        q[0][i], q[0][j], q[0][k], q[1][i], q[1][j], q[1][k], q[2][i], q[2][j], q[2][k],
    )
}

/// The split with the largest `|det A|`, and that value.
fn best_split(q: &[[f64; 10]; 3]) -> (usize, f64) {
    (0..3)
        .map(|s| (s, block_det(q, &SPLITS[s]).abs()))
        .fold((2, -1.0), |best, c| if c.1 > best.1 { c } else { best })
}

/// The symmetric matrix `S`, linear part `b` and constant `c` of `X^T S X + b^T X + c`.
fn parts(q: &[f64; 10]) -> (Matrix3<f64>, Vector3<f64>, f64) {
    let s = Matrix3::new(
        q[0],
        0.5 * q[1],
        0.5 * q[2],
        0.5 * q[1],
        q[3],
        0.5 * q[4],
        0.5 * q[2],
        0.5 * q[4],
        q[5],
    );
    (s, Vector3::new(q[6], q[7], q[8]), q[9])
}

fn turn_matrix() -> Matrix3<f64> {
    matrix_from_rvec(&Vector3::from(TURN_RVEC))
}

/// The quadrics in the turned unknowns `X = R X'`: `S' = R^T S R`, `b' = R^T b`.
fn turned(q: &[[f64; 10]; 3]) -> [[f64; 10]; 3] {
    let r = turn_matrix();
    q.map(|row| {
        let (s, b, c) = parts(&row);
        let s = r.transpose() * s * r;
        let b = r.transpose() * b;
        [
            s[(0, 0)],
            2.0 * s[(0, 1)],
            2.0 * s[(0, 2)],
            s[(1, 1)],
            2.0 * s[(1, 2)],
            s[(2, 2)],
            b.x,
            b.y,
            b.z,
            c,
        ]
    })
}

/// A point of the turned frame in the original unknowns.
fn unturn(p: &[f64; 3]) -> [f64; 3] {
    let x = turn_matrix() * Vector3::new(p[0], p[1], p[2]);
    [x.x, x.y, x.z]
}

/// `out += s a b` (polynomials lowest degree first; `out` long enough).
#[inline(always)]
fn add_product(out: &mut [f64], s: f64, a: &[f64], b: &[f64]) {
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += s * x * y;
        }
    }
}

/// `out += s a`.
#[inline(always)]
fn add_scaled(out: &mut [f64], s: f64, a: &[f64]) {
    for (o, x) in out.iter_mut().zip(a) {
        *o += s * x;
    }
}

/// The reduction rules `[u^2, uv, v^2] = p(h) u + q(h) v + r(h)`: the three `p` (lowest degree first), `q`
/// and `r`; `None` when the block is singular.
type Rules = ([[f64; 2]; 3], [[f64; 2]; 3], [[f64; 3]; 3]);

fn reduction_rules(q: &[[f64; 10]; 3], split: &Split) -> Option<Rules> {
    let inv = block(q, split).try_inverse()?;
    let col = |k: usize| {
        Vector3::new(
            q[0][split.index[k]],
            q[1][split.index[k]],
            q[2][split.index[k]],
        )
    };
    // Solve A [u^2, uv, v^2] = -(rest) column by column: uh, u, vh, v, h^2, h, 1.
    let [uh, u, vh, v, hh, h, one]: [Vector3<f64>; 7] =
        std::array::from_fn(|k| -(inv * col(k + 3)));
    let p = std::array::from_fn(|i| [u[i], uh[i]]);
    let qq = std::array::from_fn(|i| [v[i], vh[i]]);
    let r = std::array::from_fn(|i| [one[i], h[i], hh[i]]);
    Some((p, qq, r))
}

/// The 3x3 polynomial matrix `M(h)` of the module documentation: rows `(u, v, 1)` coefficients of the three
/// consistency relations, lowest degree first (degrees 2, 2, 3 / 2, 2, 3 / 3, 3, 4; padded to five).
fn consistency_matrix(rules: &Rules) -> [[[f64; 5]; 3]; 3] {
    let ([p1, p2, p3], [q1, q2, q3], [r1, r2, r3]) = rules;
    let mut m = [[[0.0; 5]; 3]; 3];
    // u (uv) - v (u^2).
    add_product(&mut m[0][0], 1.0, q2, p2);
    add_product(&mut m[0][0], -1.0, q1, p3);
    add_scaled(&mut m[0][0], 1.0, r2);
    add_product(&mut m[0][1], 1.0, p2, q1);
    add_product(&mut m[0][1], 1.0, q2, q2);
    add_product(&mut m[0][1], -1.0, p1, q2);
    add_product(&mut m[0][1], -1.0, q1, q3);
    add_scaled(&mut m[0][1], -1.0, r1);
    add_product(&mut m[0][2], 1.0, p2, r1);
    add_product(&mut m[0][2], 1.0, q2, r2);
    add_product(&mut m[0][2], -1.0, p1, r2);
    add_product(&mut m[0][2], -1.0, q1, r3);
    // u (v^2) - v (uv).
    add_product(&mut m[1][0], 1.0, p3, p1);
    add_product(&mut m[1][0], 1.0, q3, p2);
    add_product(&mut m[1][0], -1.0, p2, p2);
    add_product(&mut m[1][0], -1.0, q2, p3);
    add_scaled(&mut m[1][0], 1.0, r3);
    add_product(&mut m[1][1], 1.0, p3, q1);
    add_product(&mut m[1][1], -1.0, p2, q2);
    add_scaled(&mut m[1][1], -1.0, r2);
    add_product(&mut m[1][2], 1.0, p3, r1);
    add_product(&mut m[1][2], 1.0, q3, r2);
    add_product(&mut m[1][2], -1.0, p2, r2);
    add_product(&mut m[1][2], -1.0, q2, r3);
    // (u^2)(v^2) - (uv)^2 = cuu u^2 + cuv uv + cvv v^2 + cu u + cv v + c1, reduced once more.
    let (mut cuu, mut cuv, mut cvv) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    add_product(&mut cuu, 1.0, p1, p3);
    add_product(&mut cuu, -1.0, p2, p2);
    add_product(&mut cuv, 1.0, p1, q3);
    add_product(&mut cuv, 1.0, q1, p3);
    add_product(&mut cuv, -2.0, p2, q2);
    add_product(&mut cvv, 1.0, q1, q3);
    add_product(&mut cvv, -1.0, q2, q2);
    let [row_u, row_v, row_1] = &mut m[2];
    add_product(row_u, 1.0, p1, r3);
    add_product(row_u, 1.0, r1, p3);
    add_product(row_u, -2.0, p2, r2);
    add_product(row_v, 1.0, q1, r3);
    add_product(row_v, 1.0, r1, q3);
    add_product(row_v, -2.0, q2, r2);
    add_product(row_1, 1.0, r1, r3);
    add_product(row_1, -1.0, r2, r2);
    for (c, (p, (q, r))) in [cuu, cuv, cvv]
        .iter()
        .zip(rules.0.iter().zip(rules.1.iter().zip(&rules.2)))
    {
        add_product(row_u, 1.0, c, p);
        add_product(row_v, 1.0, c, q);
        add_product(row_1, 1.0, c, r);
    }
    m
}

/// `det M(h)`, of degree 8 (lowest degree first).
fn determinant(m: &[[[f64; 5]; 3]; 3]) -> [f64; 9] {
    // Cofactors of the first row, by the degrees of the entries (rows 2, 2, 3 / 2, 2, 3 / 3, 3, 4).
    let e = |i: usize, j: usize, len: usize| &m[i][j][..len];
    let mut c0 = [0.0; 7];
    add_product(&mut c0, 1.0, e(1, 1, 3), e(2, 2, 5));
    add_product(&mut c0, -1.0, e(1, 2, 4), e(2, 1, 4));
    let mut c1 = [0.0; 7];
    add_product(&mut c1, 1.0, e(1, 2, 4), e(2, 0, 4));
    add_product(&mut c1, -1.0, e(1, 0, 3), e(2, 2, 5));
    let mut c2 = [0.0; 6];
    add_product(&mut c2, 1.0, e(1, 0, 3), e(2, 1, 4));
    add_product(&mut c2, -1.0, e(1, 1, 3), e(2, 0, 4));
    let mut det = [0.0; 9];
    add_product(&mut det, 1.0, e(0, 0, 3), &c0);
    add_product(&mut det, 1.0, e(0, 1, 3), &c1);
    add_product(&mut det, 1.0, e(0, 2, 4), &c2);
    det
}

/// The points `[x, y, z]` of the hidden-variable elimination of one split, before polishing.
fn hidden_variable_points(q: &[[f64; 10]; 3], split: &Split) -> impl Iterator<Item = [f64; 3]> {
    let rules = reduction_rules(q, split);
    let m = rules.as_ref().map(consistency_matrix);
    let (roots, count) = m
        .as_ref()
        .map_or(([0.0; 8], 0), |m| sturm::real_roots(&determinant(m)));
    let axes = split.axes;
    roots.into_iter().take(count).filter_map(move |h| {
        let m = m.as_ref()?;
        let rows: [Vector3<f64>; 3] =
            std::array::from_fn(|i| Vector3::from_fn(|j, _| poly::eval(&m[i][j], h)));
        let [u, v] = null_vector(&rows)?;
        let mut point = [0.0; 3];
        point[axes[0]] = u;
        point[axes[1]] = v;
        point[axes[2]] = h;
        Some(point)
    })
}

/// `(u, v)` of the null vector `[u, v, 1]` of a 3x3 matrix of rank two: the cross product of its two most
/// independent rows (the largest `|a x b|^2 / (|a|^2 |b|^2)`); `None` when it has no finite such vector.
fn null_vector(rows: &[Vector3<f64>; 3]) -> Option<[f64; 2]> {
    let norms: [f64; 3] = std::array::from_fn(|i| rows[i].norm_squared());
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let crosses: [Vector3<f64>; 3] =
        std::array::from_fn(|k| rows[pairs[k].0].cross(&rows[pairs[k].1]));
    let mut best = 0;
    for k in 1..3 {
        // |c_k|^2 / (n_i n_j) > |c_best|^2 / (n_i' n_j'), without the divisions.
        let (i, j) = pairs[k];
        let (bi, bj) = pairs[best];
        if crosses[k].norm_squared() * (norms[bi] * norms[bj])
            > crosses[best].norm_squared() * (norms[i] * norms[j])
        {
            best = k;
        }
    }
    let n = crosses[best];
    let (u, v) = (n.x / n.z, n.y / n.z);
    (u.is_finite() && v.is_finite()).then_some([u, v])
}

/// The monomials at `p`, in the order [`MONOMIALS`].
fn monomials_at(p: &Vector3<f64>) -> [f64; 10] {
    let (x, y, z) = (p.x, p.y, p.z);
    [x * x, x * y, x * z, y * y, y * z, z * z, x, y, z, 1.0]
}

/// The three residuals of the quadrics at `p` and their Jacobian.
fn residuals(q: &[[f64; 10]; 3], p: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let (x, y, z) = (p.x, p.y, p.z);
    let m = monomials_at(p);
    let mut r = Vector3::zeros();
    let mut j = Matrix3::zeros();
    for (i, c) in q.iter().enumerate() {
        r[i] = c.iter().zip(&m).map(|(a, b)| a * b).sum();
        j[(i, 0)] = 2.0 * c[0] * x + c[1] * y + c[2] * z + c[6];
        j[(i, 1)] = c[1] * x + 2.0 * c[3] * y + c[4] * z + c[7];
        j[(i, 2)] = c[2] * x + c[4] * y + 2.0 * c[5] * z + c[8];
    }
    (r, j)
}

/// The largest sum of the moduli of a quadric's terms at `p` (the scale of the residuals' rounding).
fn residual_scale(q: &[[f64; 10]; 3], p: &Vector3<f64>) -> f64 {
    let m = monomials_at(p);
    q.iter()
        .map(|c| c.iter().zip(&m).map(|(a, b)| (a * b).abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Newton steps on the original equations, each kept only while it lowers the residual, until the step is at the
/// level where the next one would be below rounding (Newton's quadratic convergence: the step is then taken without
/// evaluating the equations again); `None` when the point is not an intersection to `RESIDUAL_TOLERANCE`.
fn polish(q: &[[f64; 10]; 3], start: [f64; 3]) -> Option<[f64; 3]> {
    let mut p = Vector3::from(start);
    let (mut r, mut j) = residuals(q, &p);
    // The point where the residual `r` was evaluated.
    let mut evaluated = p;
    for _ in 0..NEWTON_STEPS {
        let Some(step) = solve3(&j, &r) else {
            break;
        };
        let next = p - step;
        if step.amax() <= FINAL_STEP * p.amax() {
            p = next;
            break;
        }
        let (rn, jn) = residuals(q, &next);
        if rn.amax().is_nan() || rn.amax() >= r.amax() {
            break;
        }
        (p, r, j, evaluated) = (next, rn, jn, next);
    }
    let finite = p.iter().all(|v| v.is_finite());
    (finite && r.amax() <= RESIDUAL_TOLERANCE * residual_scale(q, &evaluated))
        .then_some([p.x, p.y, p.z])
}

/// `a x = b` for a 3x3 system by Cramer's rule (the rows of the inverse are cross products of the columns over the
/// determinant); `None` when `a` is singular. Newton's steps need no pivoting: a step that does not lower the
/// residual is rejected.
fn solve3(a: &Matrix3<f64>, b: &Vector3<f64>) -> Option<Vector3<f64>> {
    let (c0, c1, c2) = (a.column(0), a.column(1), a.column(2));
    let (x0, x1, x2) = (c1.cross(&c2), c2.cross(&c0), c0.cross(&c1));
    let det = c0.dot(&x0);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some(Vector3::new(x0.dot(b), x1.dot(b), x2.dot(b)) / det)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::{SMatrix, SVector};

    fn monomials(p: &[f64; 3]) -> SVector<f64, 10> {
        let [x, y, z] = *p;
        SVector::from([x * x, x * y, x * z, y * y, y * z, z * z, x, y, z, 1.0])
    }

    /// Three random quadrics of the net through seven points (their 3-dimensional space): by Cayley-Bacharach
    /// they meet in an eighth point, real as well.
    fn net_through(points: &[[f64; 3]; 7], rng: &mut Rng) -> [[f64; 10]; 3] {
        let mut m = SMatrix::<f64, 10, 10>::zeros();
        for (i, p) in points.iter().enumerate() {
            m.set_row(i, &monomials(p).transpose());
        }
        let svd = (m.transpose() * m).symmetric_eigen();
        let mut order: Vec<usize> = (0..10).collect();
        order.sort_by(|&a, &b| svd.eigenvalues[a].total_cmp(&svd.eigenvalues[b]));
        let basis: Vec<SVector<f64, 10>> = order[..3]
            .iter()
            .map(|&k| svd.eigenvectors.column(k).into())
            .collect();
        [0, 1, 2].map(|_| {
            let c = basis[0] * rng.normal() + basis[1] * rng.normal() + basis[2] * rng.normal();
            std::array::from_fn(|k| c[k])
        })
    }

    fn found(solutions: &[[f64; 3]], p: &[f64; 3], tol: f64) -> bool {
        let scale = 1.0 + p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        solutions
            .iter()
            .any(|s| s.iter().zip(p).all(|(a, b)| (a - b).abs() < tol * scale))
    }

    #[test]
    fn eight_real_points_are_all_found() {
        let mut rng = Rng::new(3);
        let trials = 2000;
        let (mut hits, mut total, mut counts) = (0, 0, [0usize; 9]);
        for _ in 0..trials {
            let pts: [[f64; 3]; 7] =
                std::array::from_fn(|_| [rng.normal(), rng.normal(), rng.normal()]);
            let q = net_through(&pts, &mut rng);
            let sols = intersect_three_quadrics(&q);
            counts[sols.len().min(8)] += 1;
            for p in &pts {
                total += 1;
                hits += found(&sols, p, 1e-9) as usize;
            }
        }
        eprintln!("counts {counts:?}, found {hits}/{total}");
        assert!(hits as f64 >= 0.999 * total as f64, "found {hits}/{total}");
        assert!(counts[8] as f64 >= 0.99 * trials as f64, "{counts:?}");
    }

    /// Three random quadrics through the given points (random members of the space of quadrics through them).
    fn through(points: &[[f64; 3]], rng: &mut Rng) -> [[f64; 10]; 3] {
        let mut m = SMatrix::<f64, 10, 10>::zeros();
        for (i, p) in points.iter().enumerate() {
            m.set_row(i, &monomials(p).transpose());
        }
        let eig = (m.transpose() * m).symmetric_eigen();
        let mut order: Vec<usize> = (0..10).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let basis: Vec<SVector<f64, 10>> = order[..10 - points.len()]
            .iter()
            .map(|&k| eig.eigenvectors.column(k).into())
            .collect();
        [0, 1, 2].map(|_| {
            let c = basis
                .iter()
                .fold(SVector::<f64, 10>::zeros(), |acc, b| acc + b * rng.normal());
            std::array::from_fn(|k| c[k])
        })
    }

    #[test]
    fn known_points_of_random_systems_at_any_scale() {
        let mut rng = Rng::new(4);
        let trials = 3000;
        let (mut hits, mut total, mut even) = (0, 0, 0);
        for _ in 0..trials {
            let scale = 10f64.powf(rng.uniform_in(-2.0, 2.0));
            let pts: [[f64; 3]; 4] = std::array::from_fn(|_| {
                [
                    rng.normal() * scale,
                    rng.normal() * scale,
                    rng.normal() * scale,
                ]
            });
            let q = through(&pts, &mut rng);
            let sols = intersect_three_quadrics(&q);
            assert!(sols.len() <= MAX_INTERSECTIONS);
            even += sols.len().is_multiple_of(2) as usize;
            for p in &pts {
                total += 1;
                hits += found(&sols, p, 1e-9 * scale.max(1.0)) as usize;
            }
        }
        assert!(hits as f64 >= 0.999 * total as f64, "found {hits}/{total}");
        // Complex points come in conjugate pairs: an odd count is a lost or a doubled point.
        assert!(
            even as f64 >= 0.99 * trials as f64,
            "{even}/{trials} even counts"
        );
    }

    #[test]
    fn systems_without_squares_are_solved_in_the_turned_frame() {
        // xy = a, yz = b, xz = c: x = +-sqrt(ac/b), y = a/x, z = c/x; every block of squares is singular.
        let (a, b, c) = (2.0, 3.0, 0.5);
        let q = [
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -a],
            [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -b],
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -c],
        ];
        let unit = unit_norm(&q).unwrap();
        assert!(best_split(&unit).1 < SINGULAR_BLOCK);
        let sols = intersect_three_quadrics(&q);
        assert_eq!(sols.len(), 2, "{sols:?}");
        for sign in [1.0, -1.0] {
            let x = sign * (a * c / b).sqrt();
            assert!(found(&sols, &[x, a / x, c / x], 1e-12), "{sols:?}");
        }
    }

    #[test]
    fn degenerate_systems_give_no_point_and_no_nan() {
        let mut rng = Rng::new(6);
        let pts: [[f64; 3]; 4] =
            std::array::from_fn(|_| [rng.normal(), rng.normal(), rng.normal()]);
        let q = through(&pts, &mut rng);
        let mut zero = q;
        zero[1] = [0.0; 10];
        assert!(intersect_three_quadrics(&zero).is_empty());
        let mut nan = q;
        nan[2][4] = f64::NAN;
        assert!(intersect_three_quadrics(&nan).is_empty());
        let mut inf = q;
        inf[0][9] = f64::INFINITY;
        assert!(intersect_three_quadrics(&inf).is_empty());
        // Two equal quadrics share a curve with the third.
        let twice = [q[0], q[0], q[2]];
        assert!(intersect_three_quadrics(&twice).is_empty());
        // Three planes' squares: (x - 1)^2, (y - 2)^2, (z + 1)^2 meet in one point of multiplicity 8,
        // which Newton's method approaches linearly: found roughly, if at all.
        let squares = [
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -4.0, 0.0, 4.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 1.0],
        ];
        for p in intersect_three_quadrics(&squares) {
            assert!(p.iter().all(|v| v.is_finite()));
            assert!(found(&[p], &[1.0, 2.0, -1.0], 1e-2), "{p:?}");
        }
    }

    #[test]
    fn a_linear_constraint_on_a_rotation_is_a_quadric_in_its_cayley_parameters() {
        let mut rng = Rng::new(8);
        for _ in 0..100 {
            let q = [rng.normal(), rng.normal(), rng.normal()];
            let g = Matrix3::from_fn(|_, _| rng.normal());
            let b = rng.normal();
            let r = cayley_rotation(&q);
            let quaternion = crate::pose::matrix_from_quaternion([1.0, q[0], q[1], q[2]]);
            assert!((r - quaternion).amax() < 1e-15);
            let value = g.component_mul(&r).sum() - b;
            let m = monomials(&q);
            let quadric: f64 = cayley_quadric(&g, b)
                .iter()
                .zip(m.iter())
                .map(|(c, v)| c * v)
                .sum();
            let scale = 1.0 + q.iter().map(|v| v * v).sum::<f64>();
            assert!(
                (quadric - value * scale).abs() < 1e-12 * scale * (1.0 + g.amax()),
                "{quadric} {value}"
            );
            let skew = Matrix3::new(0.0, -q[2], q[1], q[2], 0.0, -q[0], -q[1], q[0], 0.0);
            let c = Matrix3::identity() * (2.0 - scale)
                + skew * 2.0
                + Vector3::from(q) * Vector3::from(q).transpose() * 2.0;
            assert!((r * scale - c).amax() < 1e-12 * scale);
        }
    }
}
