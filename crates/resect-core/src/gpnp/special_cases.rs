//! Special and singular cases of the NP3P problem: C.-S. Chen, W.-Y. Chang, "On pose recovery for generalized
//! visual sensors", IEEE TPAMI 26(7), 2004, end of Section 3.1 (the singular cases) and Section 3.2 (Cases 1-5).
//!
//! [`classify3`] recognizes the geometry of three point-ray pairs; [`super::np3p::np3p`] dispatches on it:
//! - Case 2, perspective (the three lines meet in one point `C`): the P3P problem. Solved in closed form by the
//!   project's Lambda Twist P3P ([`crate::pnp::p3p::p3p`]) on the bearings from `C` ([`perspective3`]). A ray
//!   whose origin lies before `C` (`(C - c_k) . v_k > 0`) may hold its point on either side of `C`, so both
//!   bearings `+-v_k` are tried for such rays and the ray condition `s_k > 0` decides.
//! - Case 1, partially parallel (two of the lines parallel): the parallel pair becomes `(l_1, l_2)`, the foot of
//!   their (non-unique) common perpendicular is taken at `c_1`, `B_2` of eq. (7) is constant and the polynomial of
//!   Section 3.1 is of degree four; the general machinery solves it (the quartic is solved by the same real-root
//!   finder rather than by Ferrari's formula, which is less accurate near double roots).
//! - Case 3, parallel planes (the three directions coplanar, so the rays lie in parallel planes): the paper's
//!   frame (origin `c_1`, x along `v_1`, z the planes' normal) gives eq. (9)-(11); eliminating `d` gives the conic
//!   (13) in the heights `alpha, beta` of `Q_2, Q_3` above ray 1's line, and (14) is the third side. Both are
//!   written here in the ray parameters `s_2, s_3` (`alpha = c_2y + s_2 v_2y` is linear in `s_2`), which avoids
//!   the paper's division by `v_2y, v_3y`; their resultant in `s_3` is the quartic in `s_2`
//!   ([`parallel_planes3`]). The axis ray is the one least parallel to the other two.
//! - Case 4, linear pushbroom (the origins on one line, the line of motion, crossing parallel view planes): the
//!   same quartic with the in-plane origins and heights `lambda_k m` of the origins' positions `lambda_k` along
//!   the motion direction `m` ([`linear_pushbroom3`]).
//! - Case 5, orthographic (all three rays parallel), and the collinear case: singular, infinitely many solutions
//!   (a translation along the rays, a rotation about the points' line); no pose is returned, and the public entry
//!   point reports a `Degenerate` error that names the case ([`rays_all_parallel`], [`points_collinear`]).

use super::ray_geometry::{pose_on_rays, PARALLEL_SINE};
use crate::geometry::poly;
use crate::geometry::shape::{shape_ratios, COLLINEAR_RATIO};
use crate::pnp::p3p::p3p;
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector2, Vector3};

type V3 = Vector3<f64>;

/// Twice the triangle's area below this fraction of its longest squared side: collinear points.
const COLLINEAR_AREA_RATIO: f64 = 1e-9;
/// Lines within this distance (relative to the frame size) of a common point meet there (perspective).
const CONCURRENT_TOLERANCE: f64 = 1e-11;
/// `|v1 . (v2 x v3)|` below this: coplanar directions (parallel planes).
const COPLANAR_DIRECTIONS: f64 = 1e-12;
/// Origins within this distance (relative to the frame size) of one line: the line of motion of a pushbroom.
const COLLINEAR_ORIGINS: f64 = 1e-11;
/// A Case 3-4 candidate whose side equations are off by more than this (relative) before polishing is spurious.
const PLANE_PRE_TOLERANCE: f64 = 1e-4;
/// The line of motion crosses the view planes when `|m . n|` exceeds this (else the origins share one plane).
const MOTION_CROSSES_PLANES: f64 = 1e-6;

/// The geometry of three point-ray pairs (which case of Sections 3.1-3.2 applies).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geometry3 {
    /// Non-finite values or a zero direction.
    Invalid,
    /// The singular colinear case: the three world points on a line.
    CollinearPoints,
    /// Case 5 (singular): the three rays parallel.
    Orthographic,
    /// Case 2: the three lines meet in `centre` (frame of the solver).
    Perspective {
        /// The common point of the lines.
        centre: V3,
    },
    /// Case 1: the lines of `pair` are parallel.
    PartiallyParallel {
        /// The parallel pair.
        pair: (usize, usize),
    },
    /// Case 3: the three directions are coplanar, the rays lie in parallel planes of unit `normal`.
    ParallelPlanes {
        /// The planes' unit normal.
        normal: V3,
    },
    /// Case 4: parallel view planes of unit `normal`, the origins on a line of unit direction `motion`.
    LinearPushbroom {
        /// The view planes' unit normal.
        normal: V3,
        /// The direction of the line of motion.
        motion: V3,
    },
    /// The general case of Section 3.1.
    General,
}

impl Geometry3 {
    /// A short label (reported in the solution's stats).
    pub fn label(&self) -> &'static str {
        match self {
            Geometry3::Invalid => "invalid",
            Geometry3::CollinearPoints => "collinear points",
            Geometry3::Orthographic => "orthographic (parallel rays)",
            Geometry3::Perspective { .. } => "perspective",
            Geometry3::PartiallyParallel { .. } => "partially parallel",
            Geometry3::ParallelPlanes { .. } => "parallel planes",
            Geometry3::LinearPushbroom { .. } => "linear pushbroom",
            Geometry3::General => "general",
        }
    }
}

/// The point closest to all lines `c_k + s v_k` in the least-squares sense (Chen & Chang eq. 15):
/// `sum_k (I - v_k v_k^T) P = sum_k (I - v_k v_k^T) c_k`. When the lines are (nearly) parallel the system is
/// singular along their direction; a tiny ridge term towards the mean origin then picks the point nearest it.
pub fn virtual_centre(origins: &[V3], directions: &[V3]) -> V3 {
    let n = origins.len().max(1) as f64;
    let mut a = Matrix3::zeros();
    let mut b = V3::zeros();
    let mut mean = V3::zeros();
    for (c, v) in origins.iter().zip(directions) {
        let m = Matrix3::identity() - v * v.transpose();
        a += m;
        b += m * c;
        mean += c;
    }
    mean /= n;
    let smallest = a.symmetric_eigenvalues().min();
    if smallest > 1e-10 * a.trace() {
        if let Some(x) = a.cholesky().map(|ch| ch.solve(&b)) {
            if x.iter().all(|v| v.is_finite()) {
                return x;
            }
        }
    }
    let ridge = 1e-9 * a.trace().max(f64::MIN_POSITIVE);
    let a_r = a + Matrix3::identity() * ridge;
    let b_r = b + mean * ridge;
    a_r.cholesky()
        .map(|ch| ch.solve(&b_r))
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .unwrap_or(mean)
}

/// Which case three (normalized: longest side 1) point-ray pairs fall in.
pub fn classify3(p: &[V3; 3], c: &[V3; 3], v: &[V3; 3]) -> Geometry3 {
    let longest2 = (p[0] - p[1])
        .norm_squared()
        .max((p[0] - p[2]).norm_squared())
        .max((p[1] - p[2]).norm_squared());
    let area2 = (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
    if area2.is_nan() || area2 <= COLLINEAR_AREA_RATIO * longest2 {
        return Geometry3::CollinearPoints;
    }
    let sine = |i: usize, j: usize| v[i].cross(&v[j]).norm();
    let pairs = [(0, 1), (0, 2), (1, 2)];
    if pairs.iter().all(|&(i, j)| sine(i, j) < PARALLEL_SINE) {
        return Geometry3::Orthographic;
    }
    let centre = virtual_centre(c, v);
    let size = 1.0 + c.iter().fold(centre.norm(), |m, x| m.max(x.norm()));
    let off = (0..3)
        .map(|k| {
            let d = centre - c[k];
            (d - v[k] * d.dot(&v[k])).norm()
        })
        .fold(0.0, f64::max);
    if off <= CONCURRENT_TOLERANCE * size {
        return Geometry3::Perspective { centre };
    }
    if let Some(&pair) = pairs.iter().find(|&&(i, j)| sine(i, j) < PARALLEL_SINE) {
        return Geometry3::PartiallyParallel { pair };
    }
    if let Some(normal) = coplanar_normal(v) {
        return match motion_line(c, &normal) {
            Some(motion) => Geometry3::LinearPushbroom { normal, motion },
            None => Geometry3::ParallelPlanes { normal },
        };
    }
    Geometry3::General
}

/// The unit normal of the planes the three directions lie in (Case 3), when they are coplanar and not all
/// parallel: the normalized cross product of the least parallel pair.
pub fn coplanar_normal(v: &[V3; 3]) -> Option<V3> {
    if v[0].dot(&v[1].cross(&v[2])).abs() >= COPLANAR_DIRECTIONS {
        return None;
    }
    [(0, 1), (0, 2), (1, 2)]
        .into_iter()
        .map(|(i, j)| v[i].cross(&v[j]))
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .and_then(|n| n.try_normalize(PARALLEL_SINE))
}

/// The unit direction of the line through the three origins (Case 4's line of motion), when they are distinct,
/// on one line, and the line crosses the planes of `normal`.
pub fn motion_line(c: &[V3; 3], normal: &V3) -> Option<V3> {
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let (i, j) = pairs.into_iter().max_by(|a, b| {
        (c[a.0] - c[a.1])
            .norm()
            .total_cmp(&(c[b.0] - c[b.1]).norm())
    })?;
    let size = 1.0 + c.iter().fold(0.0f64, |m, x| m.max(x.norm()));
    let m = (c[j] - c[i]).try_normalize(COLLINEAR_ORIGINS * size)?;
    let k = 3 - i - j;
    let w = c[k] - c[i];
    let off = (w - m * w.dot(&m)).norm();
    (off <= COLLINEAR_ORIGINS * size && m.dot(normal).abs() > MOTION_CROSSES_PLANES).then_some(m)
}

/// The largest error of the squared sides `|Q0 Q1|, |Q0 Q2|, |Q1 Q2|` at ray parameters `s`.
fn side_residual(c: &[V3; 3], v: &[V3; 3], side2: &[f64; 3], s: &[f64; 3]) -> f64 {
    let q = [c[0] + v[0] * s[0], c[1] + v[1] * s[1], c[2] + v[2] * s[2]];
    [(0, 1), (0, 2), (1, 2)]
        .iter()
        .zip(side2)
        .map(|(&(i, j), d2)| ((q[i] - q[j]).norm_squared() - d2).abs())
        .fold(0.0, f64::max)
}

/// Rays of a parallel-plane problem in the frame of Case 3 (origin `c_axis`, x along `v_axis`, z the normal):
/// for the two other rays, their in-plane origins, heights `L_k` and in-plane unit directions.
struct PlaneRays {
    order: [usize; 3],
    origin: [Vector2<f64>; 2],
    height: [f64; 2],
    direction: [Vector2<f64>; 2],
}

/// The ray least parallel to the other two (the axis of the Case 3 frame), then the other two.
fn plane_order(v: &[V3; 3]) -> [usize; 3] {
    let sine = |i: usize, j: usize| v[i].cross(&v[j]).norm();
    let axis = (0..3)
        .max_by(|&a, &b| {
            let worst = |k: usize| {
                (0..3)
                    .filter(|&j| j != k)
                    .map(|j| sine(k, j))
                    .fold(f64::INFINITY, f64::min)
            };
            worst(a).total_cmp(&worst(b))
        })
        .unwrap_or(0);
    [axis, (axis + 1) % 3, (axis + 2) % 3]
}

/// The Case 3 frame's axes (rows): x along `v_axis`, z the normal made orthogonal to it, y = z x x.
fn plane_axes(v_axis: &V3, normal: &V3) -> Option<Matrix3<f64>> {
    let z = (normal - v_axis * normal.dot(v_axis)).try_normalize(PARALLEL_SINE)?;
    let y = z.cross(v_axis);
    Some(Matrix3::from_rows(&[
        v_axis.transpose(),
        y.transpose(),
        z.transpose(),
    ]))
}

/// The in-plane unit direction of a ray in the Case 3 frame.
fn in_plane(axes: &Matrix3<f64>, d: &V3) -> Option<Vector2<f64>> {
    let f = axes * d;
    Vector2::new(f.x, f.y).try_normalize(PARALLEL_SINE)
}

/// Case 3: the poses putting the points on rays that lie in parallel planes of `normal` (eq. 9-14 as a quartic).
pub fn parallel_planes3(p: &[V3; 3], c: &[V3; 3], v: &[V3; 3], normal: &V3) -> Vec<Pose> {
    let order = plane_order(v);
    let Some(axes) = plane_axes(&v[order[0]], normal) else {
        return Vec::new();
    };
    let frame = |k: usize| axes * (c[order[k]] - c[order[0]]);
    let (f1, f2) = (frame(1), frame(2));
    let (Some(w1), Some(w2)) = (in_plane(&axes, &v[order[1]]), in_plane(&axes, &v[order[2]]))
    else {
        return Vec::new();
    };
    let rays = PlaneRays {
        order,
        origin: [Vector2::new(f1.x, f1.y), Vector2::new(f2.x, f2.y)],
        height: [f1.z, f2.z],
        direction: [w1, w2],
    };
    plane_poses(p, c, v, &rays)
}

/// Case 4: the poses for a linear pushbroom device: view planes of `normal`, origins `c_k = c_axis + lambda_k m`
/// on the line of motion `m`; the Case 3 quartic with the origins written as `lambda_k (m_x, m_y)` and the heights
/// as `lambda_k m_z` in the Case 3 frame.
pub fn linear_pushbroom3(
    p: &[V3; 3],
    c: &[V3; 3],
    v: &[V3; 3],
    normal: &V3,
    motion: &V3,
) -> Vec<Pose> {
    let order = plane_order(v);
    let Some(axes) = plane_axes(&v[order[0]], normal) else {
        return Vec::new();
    };
    let m = axes * motion;
    let lambda = |k: usize| (c[order[k]] - c[order[0]]).dot(motion);
    let (l1, l2) = (lambda(1), lambda(2));
    let (Some(w1), Some(w2)) = (in_plane(&axes, &v[order[1]]), in_plane(&axes, &v[order[2]]))
    else {
        return Vec::new();
    };
    let rays = PlaneRays {
        order,
        origin: [Vector2::new(m.x, m.y) * l1, Vector2::new(m.x, m.y) * l2],
        height: [m.z * l1, m.z * l2],
        direction: [w1, w2],
    };
    plane_poses(p, c, v, &rays)
}

/// The quartic of Case 3 and its back-substitution: candidates `(s_axis, s_1, s_2)` polished on the side equations.
fn plane_poses(p: &[V3; 3], c: &[V3; 3], v: &[V3; 3], r: &PlaneRays) -> Vec<Pose> {
    let o = r.order;
    let (po, co, vo) = (o.map(|k| p[k]), o.map(|k| c[k]), o.map(|k| v[k]));
    let side2 = [
        (po[0] - po[1]).norm_squared(),
        (po[0] - po[2]).norm_squared(),
        (po[1] - po[2]).norm_squared(),
    ];
    let (h1, h2) = (r.height[0], r.height[1]);
    // a', b', c', d' of eq. (12)-(13).
    let a = side2[0] - h1 * h1;
    let b = side2[1] - h2 * h2;
    let cc = side2[2] - (h1 - h2) * (h1 - h2);
    let d = cc - a - b;
    let ([o1, o2], [w1, w2]) = (r.origin, r.direction);
    // alpha = o1.y + s1 w1.y, beta = o2.y + s2 w2.y (heights above the axis ray's line).
    let alpha = [o1.y, w1.y];
    // Eq. (13), a' beta^2 + b' alpha^2 + d' alpha beta - (a' b' - d'^2 / 4) = 0, as A s2^2 + B(s1) s2 + C(s1).
    let big_a = a * w2.y * w2.y;
    let big_b = poly::lin(2.0 * a * o2.y * w2.y, &[1.0], d * w2.y, &alpha);
    let big_c = {
        let sq = poly::mul(&alpha, &alpha);
        let mut t = poly::lin(b, &sq, d * o2.y, &alpha);
        t[0] += a * o2.y * o2.y - (a * b - 0.25 * d * d);
        t
    };
    // Eq. (14), |o1 + s1 w1 - o2 - s2 w2|^2 = c', as s2^2 + E(s1) s2 + F(s1).
    let delta = o1 - o2;
    let e = [-2.0 * delta.dot(&w2), -2.0 * w1.dot(&w2)];
    let f = [delta.norm_squared() - cc, 2.0 * delta.dot(&w1), 1.0];
    // The resultant in s2 of the two quadratics: (A F - C)^2 - (A E - B)(B F - E C), a quartic in s1.
    let af_c = poly::lin(big_a, &f, -1.0, &big_c);
    let ae_b = poly::lin(big_a, &e, -1.0, &big_b);
    let bf_ec = poly::lin(1.0, &poly::mul(&big_b, &f), -1.0, &poly::mul(&e, &big_c));
    let quartic = poly::lin(
        1.0,
        &poly::mul(&af_c, &af_c),
        -1.0,
        &poly::mul(&ae_b, &bf_ec),
    );
    let mut out = Vec::new();
    for s1 in poly::real_roots(&quartic) {
        // s2: the common root (the combination of the quadratics is linear in s2), and the roots of (14) for
        // when that combination vanishes; spurious ones fail the polishing.
        let mut s2s = Vec::new();
        let den = poly::eval(&ae_b, s1);
        if den != 0.0 {
            s2s.push(-poly::eval(&af_c, s1) / den);
        }
        let (ev, fv) = (poly::eval(&e, s1), poly::eval(&f, s1));
        let disc = ev * ev - 4.0 * fv;
        if disc >= 0.0 {
            s2s.extend([(-ev + disc.sqrt()) / 2.0, (-ev - disc.sqrt()) / 2.0]);
        }
        let x1 = o1.x + s1 * w1.x;
        let height = o1.y + s1 * w1.y;
        let across = (a - height * height).max(0.0).sqrt();
        for s2 in s2s {
            // Eq. (9): the axis ray's parameter d = x_1 +- sqrt(a' - alpha^2); the wrong sign and the spurious
            // s2 fail eq. (10)-(11) and are dropped before polishing.
            for s0 in [x1 + across, x1 - across] {
                let s = [s0, s1, s2];
                if side_residual(&co, &vo, &side2, &s)
                    <= PLANE_PRE_TOLERANCE * (1.0 + side2[0] + side2[1])
                {
                    out.extend(pose_on_rays(&po, &co, &vo, &side2, s));
                }
            }
        }
    }
    out
}

/// Case 2: the poses of three points on three rays through `centre`, by P3P on the bearings from `centre`.
pub fn perspective3(p: &[V3; 3], c: &[V3; 3], v: &[V3; 3], centre: &V3) -> Vec<Pose> {
    // u_k: the parameter of the centre on ray k; a point at s_k > 0 has bearing sign(s_k - u_k) v_k.
    let u = [0, 1, 2].map(|k| (centre - c[k]).dot(&v[k]));
    let mut out = Vec::new();
    for mask in 0u8..8 {
        if (0..3).any(|k| mask & (1 << k) != 0 && u[k] <= 0.0) {
            continue;
        }
        let bearings = [0, 1, 2].map(|k| if mask & (1 << k) != 0 { -v[k] } else { v[k] });
        for pose in p3p(p, &bearings) {
            let moved = Pose::new(pose.rotation, pose.translation + centre);
            let on_rays = (0..3).all(|k| (moved.transform(&p[k]) - c[k]).dot(&v[k]) > 0.0);
            if on_rays {
                out.push(moved);
            }
        }
    }
    out
}

/// Whether every ray is parallel to the first (the orthographic case, Section 3.2 Case 5 and Section 4.2: the
/// translation along the common direction is undetermined).
pub fn rays_all_parallel(directions: &[V3]) -> bool {
    let Some(u) = directions.first().and_then(|d| d.try_normalize(0.0)) else {
        return true;
    };
    directions.iter().all(|d| {
        d.try_normalize(0.0)
            .is_none_or(|w| w.cross(&u).norm() < PARALLEL_SINE)
    })
}

/// Whether the world points are collinear (the colinear singular case: the rotation about their line is
/// undetermined), with the threshold of the central PnP entry point.
pub fn points_collinear(points: &[V3]) -> bool {
    shape_ratios(points).0 < COLLINEAR_RATIO
}
