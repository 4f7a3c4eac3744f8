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
//!    never vanishes. The roots come in closed form (Cardano for one real root; for three, the trigonometric form
//!    of the largest and the deflated quadratic for the other two), are ranked as they are, and only the chosen
//!    one is polished by two Newton steps.
//! 2. The eigen-decomposition of `D0 = sigma_p e_p e_p^T + sigma_m e_m e_m^T` with the known zero eigenvalue
//!    in closed form: `e_0` is a column of the adjugate `sigma_p sigma_m e_0 e_0^T`, the two other eigenvalues are
//!    the roots of `sigma^2 - trace(D0) sigma + trace(adj D0)`, and their eigenvectors columns of
//!    `adj(D0 - sigma I)`. `D0 = 0` splits into the two planes `e_p . Lambda = +- s e_m . Lambda`,
//!    `s = sqrt(-sigma_m / sigma_p)`.
//! 3. On each plane `Lambda = alpha e_0 + beta (e_m +- s e_p)` (the paper's substitution, written homogeneously
//!    so that no coordinate has to be divided by), `Lambda^T D Lambda = 0` for `D` one of the original conics is
//!    a quadratic in `alpha : beta`; its real roots give the directions of `Lambda`, the distances give the scale,
//!    and only all-positive depths are kept. On these planes the two forms are proportional
//!    (`Lambda^T D1 Lambda = -gamma Lambda^T D2 Lambda`), so only the larger, told by `|gamma|`, is evaluated.
//! 4. Newton steps on the three distance equations polish the depths (the Jacobian inverted in closed form), until
//!    the residuals reach their rounding floor.
//! 5. The rotation from the three point pairs: the paper's closed form is `R = Y X^-1` with
//!    `X = [x1 - x2, x1 - x3, (x1 - x2) x (x1 - x3)]` and `Y` the same of the camera-frame points `lambda_i y_i`.
//!    We map the orthonormal triad of `X` (the first column, the normal, and their cross product) onto that of
//!    `Y`, the same rotation for exact depths, but a rotation to rounding even for thin triangles, where `X^-1`
//!    amplifies the depth errors. `t` maps the world centroid onto the camera one.
//!
//! The solver allocates nothing: the poses come back in a fixed-capacity [`PoseSet`]; the conics are symmetric 3x3
//! matrices by their upper triangles, and the whole solve is inlined into one function (a few hundred
//! nanoseconds per call). Degenerate triples (coincident or collinear points, coincident bearings) give no pose;
//! nothing here panics or returns NaN.
//!
//! [`crate::pnp::p3p_many`] is the `Method::P3p` solver for more than three points.

use crate::pose::Pose;
use nalgebra::{Matrix3, Vector3};

mod pose_set;
pub use pose_set::{PoseSet, MAX_P3P_SOLUTIONS};

/// A triangle whose doubled area is below this fraction of its longest squared side counts as collinear.
const COLLINEAR_AREA_RATIO: f64 = 1e-9;
/// Bearings whose angle (sine) is below this are the same direction.
const COINCIDENT_BEARING_SINE: f64 = 1e-10;
/// Newton steps on the depths at most (exact data converges quadratically; one or two usually suffice).
const DEPTH_GN_STEPS: usize = 5;
/// Depth solutions whose distance residuals stay above this fraction of the largest distance are spurious.
const DEPTH_RESIDUAL_RATIO: f64 = 1e-6;

type V3 = Vector3<f64>;

/// Every real P3P pose (0 to 4) of three world points and their bearings (camera frame, any positive length).
pub fn p3p(points: &[V3; 3], bearings: &[V3; 3]) -> PoseSet {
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
    let min_sine2 = COINCIDENT_BEARING_SINE * COINCIDENT_BEARING_SINE;
    if y[0].cross(&y[1]).norm_squared() < min_sine2
        || y[0].cross(&y[2]).norm_squared() < min_sine2
        || y[1].cross(&y[2]).norm_squared() < min_sine2
    {
        return out;
    }
    // Work on distances relative to the largest; depths scale back by sqrt(a_max).
    let inv_max = 1.0 / a_max;
    let a = [a12 * inv_max, a13 * inv_max, a23 * inv_max];
    let b = [y[0].dot(&y[1]), y[0].dot(&y[2]), y[1].dot(&y[2])];
    let Some(fw) = triad(&d12, &normal) else {
        return out;
    };
    let (d1, d2) = conics(&a, &b);
    let Some((d0, adj0, conic)) = degenerate_member(&d1, &d2) else {
        return out;
    };
    let Some((e0, u, v)) = line_pair(&d0, &adj0) else {
        return out;
    };
    let centroid_w = (points[0] + points[1] + points[2]) * (1.0 / 3.0);
    let fw_c = [
        fw[0].dot(&centroid_w),
        fw[1].dot(&centroid_w),
        fw[2].dot(&centroid_w),
    ];
    let scale = a_max.sqrt();
    let conic_e0 = conic.mul(&e0);
    for w in [u + v, u - v] {
        let (dirs, count) = directions_on_line(&e0, &conic_e0, &w, &conic);
        for dir in &dirs[..count] {
            let Some(lambda) = depths_from_direction(dir, &y, &a) else {
                continue;
            };
            let (lambda, residual) = polish_depths(lambda, &a, &b);
            if !depths_acceptable(&lambda, &residual) {
                continue;
            }
            // The camera-frame points in units of the largest distance.
            let pc = [y[0] * lambda[0], y[1] * lambda[1], y[2] * lambda[2]];
            let (e1, e2) = (pc[0] - pc[1], pc[0] - pc[2]);
            let Some(fc) = unit_triad(&e1, &e1.cross(&e2)) else {
                continue;
            };
            // R = F_c F_w^T and t = c_c - R c_w = c_c - F_c (F_w^T c_w).
            let r = Matrix3::from_columns(&[
                fc[0] * fw[0].x + fc[1] * fw[1].x + fc[2] * fw[2].x,
                fc[0] * fw[0].y + fc[1] * fw[1].y + fc[2] * fw[2].y,
                fc[0] * fw[0].z + fc[1] * fw[1].z + fc[2] * fw[2].z,
            ]);
            let centroid_c = (pc[0] + pc[1] + pc[2]) * (scale / 3.0);
            let t = centroid_c - (fc[0] * fw_c[0] + fc[1] * fw_c[1] + fc[2] * fw_c[2]);
            // Rotation entries are bounded: a finite sum means finite entries (an overflowing t is dropped too).
            if (r.sum() + t.x + t.y + t.z).is_finite() {
                out.push(Pose::new(r, t));
            }
        }
    }
    out
}

/// `v / |v|`; `None` for a zero or NaN vector.
#[inline(always)]
fn unit(v: &V3) -> Option<V3> {
    let n2 = v.norm_squared();
    (n2 > 0.0).then(|| v * (1.0 / n2.sqrt()))
}

/// The orthonormal frame of an edge `e1` and the normal `n = e1 x e2` of the triangle: the edge, the normal
/// crossed with it, the normal. Mapping the world triad onto the camera triad is the paper's `R = Y X^-1` in exact
/// arithmetic, but stays a rotation to rounding when the triangle is thin.
#[inline(always)]
fn triad(e1: &V3, n: &V3) -> Option<[V3; 3]> {
    let l1 = e1.norm_squared();
    // The cross product of nearly parallel edges carries a component along them; remove it.
    let m = n - e1 * (e1.dot(n) / l1);
    frame(e1, l1, &m)
}

/// [`triad`] of edges of length about 1 (no overflow in `|e1|^4 |n|`), with the component of `n` along `e1`
/// removed without a division, so that both square roots are independent.
#[inline(always)]
fn unit_triad(e1: &V3, n: &V3) -> Option<[V3; 3]> {
    let l1 = e1.norm_squared();
    // |e1|^2 times the part of n orthogonal to e1.
    let m = n * l1 - e1 * e1.dot(n);
    frame(e1, l1, &m)
}

/// The right-handed frame of the edge `e1` (`l1 = |e1|^2`) and `m`, a vector orthogonal to it: `(e1, m x e1, m)`
/// normalized; `None` when either is zero.
#[inline(always)]
fn frame(e1: &V3, l1: f64, m: &V3) -> Option<[V3; 3]> {
    let l3 = m.norm_squared();
    if !(l1 > 0.0 && l3 > 0.0) {
        return None;
    }
    let (u1, u3) = (e1 * (1.0 / l1.sqrt()), m * (1.0 / l3.sqrt()));
    Some([u1, u3.cross(&u1), u3])
}

/// The bearings scaled to unit length; `None` for a zero or non-finite one.
#[inline(always)]
fn unit_bearings(bearings: &[V3; 3]) -> Option<[V3; 3]> {
    let mut y = *bearings;
    for v in &mut y {
        let n2 = v.norm_squared();
        if !(n2 > 0.0 && n2 < f64::INFINITY) {
            return None;
        }
        // Bearings that are unit to rounding are kept as they are.
        if (n2 - 1.0).abs() > 4.0 * f64::EPSILON {
            *v /= n2.sqrt();
        }
    }
    Some(y)
}

/// A symmetric 3x3 matrix by its upper triangle (the conics of the pencil).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sym3 {
    xx: f64,
    xy: f64,
    xz: f64,
    yy: f64,
    yz: f64,
    zz: f64,
}

impl Sym3 {
    /// The adjugate (`m adj(m) = det(m) I`), symmetric as well.
    #[inline(always)]
    fn adjugate(&self) -> Sym3 {
        Sym3 {
            xx: self.yy * self.zz - self.yz * self.yz,
            xy: self.xz * self.yz - self.xy * self.zz,
            xz: self.xy * self.yz - self.xz * self.yy,
            yy: self.xx * self.zz - self.xz * self.xz,
            yz: self.xy * self.xz - self.xx * self.yz,
            zz: self.xx * self.yy - self.xy * self.xy,
        }
    }

    /// The determinant, by the first row of the adjugate `adj`.
    #[inline(always)]
    fn det_with(&self, adj: &Sym3) -> f64 {
        self.xx * adj.xx + self.xy * adj.xy + self.xz * adj.xz
    }

    /// `trace(self other)`: the sum of the entrywise products.
    #[inline(always)]
    fn dot(&self, o: &Sym3) -> f64 {
        self.xx * o.xx
            + self.yy * o.yy
            + self.zz * o.zz
            + 2.0 * (self.xy * o.xy + self.xz * o.xz + self.yz * o.yz)
    }

    #[inline(always)]
    fn trace(&self) -> f64 {
        self.xx + self.yy + self.zz
    }

    /// `self * k + o`.
    #[inline(always)]
    fn scale_add(&self, k: f64, o: &Sym3) -> Sym3 {
        Sym3 {
            xx: self.xx * k + o.xx,
            xy: self.xy * k + o.xy,
            xz: self.xz * k + o.xz,
            yy: self.yy * k + o.yy,
            yz: self.yz * k + o.yz,
            zz: self.zz * k + o.zz,
        }
    }

    /// `self - k I`.
    #[inline(always)]
    fn shift(&self, k: f64) -> Sym3 {
        Sym3 {
            xx: self.xx - k,
            yy: self.yy - k,
            zz: self.zz - k,
            ..*self
        }
    }

    #[inline(always)]
    fn col(&self, k: usize) -> V3 {
        match k {
            0 => V3::new(self.xx, self.xy, self.xz),
            1 => V3::new(self.xy, self.yy, self.yz),
            _ => V3::new(self.xz, self.yz, self.zz),
        }
    }

    /// `self v`.
    #[inline(always)]
    fn mul(&self, v: &V3) -> V3 {
        V3::new(
            self.xx * v.x + self.xy * v.y + self.xz * v.z,
            self.xy * v.x + self.yy * v.y + self.yz * v.z,
            self.xz * v.x + self.yz * v.y + self.zz * v.z,
        )
    }
}

/// The conics `D1 = a23 M12 - a12 M23` and `D2 = a23 M13 - a13 M23` (`a = [a12, a13, a23]`,
/// `b = [b12, b13, b23]`), where `Lambda^T M_ij Lambda = lambda_i^2 + lambda_j^2 - 2 b_ij lambda_i lambda_j`.
#[inline(always)]
fn conics(a: &[f64; 3], b: &[f64; 3]) -> (Sym3, Sym3) {
    let [a12, a13, a23] = *a;
    let [b12, b13, b23] = *b;
    let d1 = Sym3 {
        xx: a23,
        xy: -a23 * b12,
        xz: 0.0,
        yy: a23 - a12,
        yz: a12 * b23,
        zz: -a12,
    };
    let d2 = Sym3 {
        xx: a23,
        xy: 0.0,
        xz: -a23 * b13,
        yy: -a13,
        yz: a13 * b23,
        zz: a23 - a13,
    };
    (d1, d2)
}

/// A real degenerate member `d0` of the pencil of `d1` and `d2` that is a pair of real lines (step 1), with its
/// adjugate (whose trace, the sum of the principal 2x2 minors, is `sigma_p sigma_m` for a rank-2 matrix) and the
/// original conic to intersect its lines with. On the lines of `d0 = d1 + g d2` the forms of `d1` and `d2` are
/// proportional, `q1 = -g q2`: the larger one is `d2` for `|g| <= 1` and `d1` otherwise (and the other way round
/// for the reversed pencil `g d1 + d2`).
#[inline(always)]
fn degenerate_member(d1: &Sym3, d2: &Sym3) -> Option<(Sym3, Sym3, Sym3)> {
    // det(d1 + g d2) = c3 g^3 + c2 g^2 + c1 g + c0.
    let (adj1, adj2) = (d1.adjugate(), d2.adjugate());
    let c3 = d2.det_with(&adj2);
    let c2 = adj2.dot(d1);
    let c1 = adj1.dot(d2);
    let c0 = d1.det_with(&adj1);
    let reversed = c0.abs() > c3.abs();
    let (cubic, roots, count) = if reversed {
        real_cubic_roots(c0, c1, c2, c3)
    } else {
        real_cubic_roots(c3, c2, c1, c0)
    };
    let member = |root: f64| {
        let d0 = if reversed {
            d1.scale_add(root, d2)
        } else {
            d2.scale_add(root, d1)
        };
        (d0, d0.adjugate())
    };
    // The most clearly indefinite member: sigma_p sigma_m most negative relative to the norm. The roots are
    // ranked before their polish, which only the chosen one needs.
    let mut best: Option<(f64, f64, f64)> = None;
    for &root in &roots[..count] {
        let (d0, adj) = member(root);
        let m2 = adj.trace();
        let norm2 = d0.dot(&d0);
        if !(norm2 > 0.0 && norm2.is_finite()) {
            continue;
        }
        // -m2 / norm2 > -m2_best / norm2_best, without the divisions.
        if best.is_none_or(|(m2_best, norm2_best, _)| m2 * norm2_best < m2_best * norm2) {
            best = Some((m2, norm2, root));
        }
    }
    let (_, _, root) = best?;
    let root = polish_cubic_root(root, &cubic);
    let (d0, adj) = member(root);
    let conic = if (root.abs() <= 1.0) != reversed {
        *d2
    } else {
        *d1
    };
    Some((d0, adj, conic))
}

/// A root of the monic cubic `m = [b, c, d]` polished by one Halley step (cubic convergence; none where the step
/// is not finite).
#[inline(always)]
fn polish_cubic_root(x: f64, m: &[f64; 3]) -> f64 {
    let [b, c, d] = *m;
    let f = ((x + b) * x + c) * x + d;
    let df = (3.0 * x + 2.0 * b) * x + c;
    let ddf = 6.0 * x + 2.0 * b;
    let step = 2.0 * f * df / (2.0 * df * df - f * ddf);
    if step.is_finite() {
        x - step
    } else {
        x
    }
}

/// The real roots of `c3 x^3 + c2 x^2 + c1 x + c0` (`|c3| >= |c0|` expected), before their polish by
/// [`polish_cubic_root`], with the monic coefficients `[c2, c1, c0] / c3` that it takes. With three real roots
/// the trigonometric form gives the largest and the other two come from the deflated quadratic, so only one
/// cosine is evaluated.
#[inline(always)]
fn real_cubic_roots(c3: f64, c2: f64, c1: f64, c0: f64) -> ([f64; 3], [f64; 3], usize) {
    let mut roots = [0.0; 3];
    if !(c3 != 0.0 && c3.is_finite()) {
        // Then c0 = 0 as well and 0 is a root (the first conic is itself degenerate).
        return ([0.0; 3], roots, 1);
    }
    let inv = 1.0 / c3;
    let m = [c2 * inv, c1 * inv, c0 * inv];
    let [b, c, d] = m;
    // Depressed cubic t^3 + p t + q with x = t - b / 3.
    let shift = b * (1.0 / 3.0);
    let p = c - b * shift;
    let q = d - c * shift + 2.0 * shift * shift * shift;
    let (half_q, third_p) = (0.5 * q, p * (1.0 / 3.0));
    let disc = half_q * half_q + third_p * third_p * third_p;
    if disc > 0.0 {
        // One real root (Cardano, with the cancellation-free sign choice).
        let u = (-half_q - disc.sqrt().copysign(q)).cbrt();
        let t = if u != 0.0 { u - third_p / u } else { 0.0 };
        roots[0] = t - shift;
        return (m, roots, 1);
    }
    // Three real roots; p <= 0 here.
    let amp = 2.0 * (-third_p).max(0.0).sqrt();
    if amp == 0.0 {
        roots[0] = -shift;
        return (m, roots, 1);
    }
    let arg = (3.0 * q / (p * amp)).clamp(-1.0, 1.0);
    // The largest root.
    let r = amp * (arg.acos() * (1.0 / 3.0)).cos() - shift;
    // x^3 + b x^2 + c x + d = (x - r)(x^2 + e x + f).
    let e = b + r;
    let f = c + e * r;
    let h = (0.25 * e * e - f).max(0.0).sqrt();
    let r1 = -0.5 * e - h.copysign(e);
    let r2 = if r1 != 0.0 { f / r1 } else { 0.0 };
    (m, [r, r1, r2], 3)
}

/// `(e0, u, v)` of a degenerate conic, see [`line_pair`].
type LinePair = (V3, V3, V3);

/// The column of the largest diagonal entry of a (nearly) rank-1 symmetric matrix `c e e^T`: a multiple of `e`,
/// the best conditioned one.
#[inline(always)]
fn largest_column(m: &Sym3) -> V3 {
    let (x, y, z) = (m.xx.abs(), m.yy.abs(), m.zz.abs());
    let k = if x >= y && x >= z {
        0
    } else if y >= z {
        1
    } else {
        2
    };
    m.col(k)
}

/// `e` of a (nearly) rank-1 symmetric matrix `c e e^T`, normalized.
#[inline(always)]
fn rank_one_vector(m: &Sym3) -> Option<V3> {
    let c = largest_column(m);
    let n2 = c.norm_squared();
    (n2 > 0.0 && n2.is_finite()).then(|| c * (1.0 / n2.sqrt()))
}

/// The known-zero eigen-decomposition of a degenerate conic `d0` with adjugate `adj0` (step 2):
/// `d0 = sigma_p ep ep^T + sigma_m em em^T` with the null vector `e0` (a column of
/// `adj0 = sigma_p sigma_m e0 e0^T`) splits into the lines through `e0` along `em +- s ep`,
/// `s = sqrt(-sigma_m / sigma_p)`. Returns `e0` and the two halves `u`, `v` of the unit directions `u +- v` of the
/// lines. The non-zero eigenvalues are the roots of `sigma^2 - trace(d0) sigma + trace(adj0)`. `None` when `d0`
/// is not a pair of real lines.
#[inline(always)]
fn line_pair(d0: &Sym3, adj0: &Sym3) -> Option<LinePair> {
    let e0 = rank_one_vector(adj0)?;
    let m2 = adj0.trace();
    let tr = d0.trace();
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
    // adj(d0 - big I) is a multiple of e_big e_big^T.
    let e_big = largest_column(&d0.shift(big).adjugate());
    // Orthogonalize against e0 (exact in theory), normalize and complete the frame.
    let e_big = unit(&(e_big - e0 * e0.dot(&e_big)))?;
    let e_small = e0.cross(&e_big);
    let (sp, sm, ep, em) = if big > 0.0 {
        (big, small, e_big, e_small)
    } else {
        (small, big, e_small, e_big)
    };
    // A tangent pair (sigma_m = 0 up to rounding) still gives its double line.
    if !(sp > 0.0 && sm <= 1e-12 * sp && sp.is_finite() && sm.is_finite()) {
        return None;
    }
    // The paper's em +- s ep with s = sqrt(-sm / sp), scaled to unit length by 1 / sqrt(1 + s^2).
    let inv = 1.0 / (sp - sm);
    Some((e0, em * (sp * inv).sqrt(), ep * (-sm * inv).max(0.0).sqrt()))
}

/// The directions `Lambda = alpha e0 + beta w` on one line where the original conic `d` vanishes (step 3): at most
/// two, from the homogeneous quadratic `A alpha^2 + 2 B alpha beta + C beta^2 = 0` of `d` on the line (`d_e0` is
/// `d e0`, shared by both lines).
#[inline(always)]
fn directions_on_line(e0: &V3, d_e0: &V3, w: &V3, d: &Sym3) -> ([V3; 2], usize) {
    let (qa, qb, qc) = (e0.dot(d_e0), d_e0.dot(w), w.dot(&d.mul(w)));
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    let mut dirs = [V3::zeros(); 2];
    if !(scale > 0.0 && scale.is_finite()) {
        return (dirs, 0);
    }
    let disc = qb * qb - qa * qc;
    // A slightly negative discriminant (relative to the coefficients) is a rounded double root.
    if disc < -1e-12 * scale * scale {
        return (dirs, 0);
    }
    let q = -(qb + disc.max(0.0).sqrt().copysign(qb));
    if q != 0.0 {
        // The roots alpha : beta = q : qa and qc : q.
        dirs[0] = e0 * q + w * qa;
        dirs[1] = e0 * qc + w * q;
        (dirs, 2)
    } else {
        dirs[0] = if qa == 0.0 { *e0 } else { *w };
        (dirs, 1)
    }
}

/// Positive depths along a direction, scaled to the distances (`None` for mixed signs).
#[inline(always)]
fn depths_from_direction(dir: &V3, y: &[V3; 3], a: &[f64; 3]) -> Option<[f64; 3]> {
    let dir = if dir.x + dir.y + dir.z < 0.0 {
        -dir
    } else {
        *dir
    };
    if !(dir.x > 0.0 && dir.y > 0.0 && dir.z > 0.0) {
        return None;
    }
    let (p0, p1, p2) = (y[0] * dir.x, y[1] * dir.y, y[2] * dir.z);
    let model = (p0 - p1).norm_squared() + (p0 - p2).norm_squared() + (p1 - p2).norm_squared();
    let k = ((a[0] + a[1] + a[2]) / model).sqrt();
    k.is_finite().then(|| [dir.x * k, dir.y * k, dir.z * k])
}

/// The residuals of the distance equations `lambda_i^2 + lambda_j^2 - 2 b_ij lambda_i lambda_j - a_ij`.
#[inline(always)]
fn depth_residuals(l: &[f64; 3], a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        l[0] * l[0] + l[1] * l[1] - 2.0 * b[0] * l[0] * l[1] - a[0],
        l[0] * l[0] + l[2] * l[2] - 2.0 * b[1] * l[0] * l[2] - a[1],
        l[1] * l[1] + l[2] * l[2] - 2.0 * b[2] * l[1] * l[2] - a[2],
    ]
}

#[inline(always)]
fn norm2(r: &[f64; 3]) -> f64 {
    r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
}

/// Newton steps on the three distance equations in the three depths (step 4), the Jacobian inverted in closed
/// form (its three zeros make the adjugate short); a step is kept only when it lowers the residual. Returns the
/// depths and their residuals.
#[inline(always)]
fn polish_depths(mut l: [f64; 3], a: &[f64; 3], b: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
    let mut r = depth_residuals(&l, a, b);
    let mut rn = norm2(&r);
    // The rounding floor of the residuals: about one ulp of the squared depths.
    let floor = f64::EPSILON * (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]);
    let floor = floor * floor;
    for _ in 0..DEPTH_GN_STEPS {
        if rn <= floor {
            break;
        }
        // J / 2 = [[x11, x12, 0], [x21, 0, x23], [0, x32, x33]].
        let (x11, x12) = (l[0] - b[0] * l[1], l[1] - b[0] * l[0]);
        let (x21, x23) = (l[0] - b[1] * l[2], l[2] - b[1] * l[0]);
        let (x32, x33) = (l[1] - b[2] * l[2], l[2] - b[2] * l[1]);
        let det = -(x11 * x23 * x32 + x12 * x21 * x33);
        let k = 0.5 / det;
        let step = [
            (-x23 * x32 * r[0] - x12 * x33 * r[1] + x12 * x23 * r[2]) * k,
            (-x21 * x33 * r[0] + x11 * x33 * r[1] - x11 * x23 * r[2]) * k,
            (x21 * x32 * r[0] - x11 * x32 * r[1] - x12 * x21 * r[2]) * k,
        ];
        let next = [l[0] - step[0], l[1] - step[1], l[2] - step[2]];
        let r_next = depth_residuals(&next, a, b);
        let rn_next = norm2(&r_next);
        // Also stops on a singular Jacobian (a NaN or infinite step).
        if rn_next.is_nan() || rn_next >= rn {
            break;
        }
        l = next;
        r = r_next;
        rn = rn_next;
    }
    (l, r)
}

/// Positive finite depths that satisfy the distance equations (`residual` their residuals).
#[inline(always)]
fn depths_acceptable(l: &[f64; 3], residual: &[f64; 3]) -> bool {
    // The sum of positive depths is finite exactly when each is; a NaN fails every comparison.
    l[0] > 0.0
        && l[1] > 0.0
        && l[2] > 0.0
        && (l[0] + l[1] + l[2]) < f64::INFINITY
        && residual[0].abs() <= DEPTH_RESIDUAL_RATIO
        && residual[1].abs() <= DEPTH_RESIDUAL_RATIO
        && residual[2].abs() <= DEPTH_RESIDUAL_RATIO
}

#[cfg(test)]
mod tests;
