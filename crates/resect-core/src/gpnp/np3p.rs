//! The exact non-perspective three-point problem (NP3P): C.-S. Chen, W.-Y. Chang, "On pose recovery for
//! generalized visual sensors", IEEE TPAMI 26(7), 2004, Section 3.1.
//!
//! Three world points `P_k` are seen along three rays `(c_k, v_k)` of a generalized device; the transformed points
//! `Q_k = R P_k + t` lie on the rays and keep the triangle's sides `a = |P1 P2|`, `b = |P1 P3|`, `c = |P2 P3|`.
//!
//! The paper's frames: `l_ij` is the common perpendicular of the lines `l_i` and `l_j`, meeting `l_i` at `q_ij`;
//! `d_ij = |q_ij q_ji|`, `theta_ij` is the angle between `v_i` and `v_j`. With `t_1` the signed distance from
//! `q_12` to `Q_1` along `v_1`, `t_2` from `q_21` to `Q_2`, `t_3` from `q_31` to `Q_3`, and the offsets
//! `d_1 = (q_13 - q_12) . v_1`, `d_2 = (q_23 - q_21) . v_2`, `d_3 = (q_32 - q_31) . v_3`, the sides give
//! - eq. (1): `t_2^2 - 2 t_1 t_2 cos th12 + t_1^2 = a^2 - d12^2`,
//! - eq. (3): `t_3^2 - 2 (t_1 - d_1) t_3 cos th13 + (t_1 - d_1)^2 = b^2 - d13^2`,
//! - eq. (4): `(t_3 - d_3)^2 - 2 (t_3 - d_3)(t_2 - d_2) cos th23 + (t_2 - d_2)^2 = c^2 - d23^2`.
//!
//! Eq. (5)-(6) solve (1) and (3) for `t_2 = t_1 cos th12 +- sqrt(B_2)` and
//! `t_3 = (t_1 - d_1) cos th13 +- sqrt(C_2)`; substituted into (4) they give eq. (7),
//! `A_2 +- A_1 sqrt(B_2) = +- B_1 sqrt(C_2) +- 2 cos th23 sqrt(B_2 C_2)`, with the paper's `A, B, A_1, A_2, B_1,
//! B_2, C_2` (polynomials in `t_1` of degree at most 2). Squaring once gives eq. (8),
//! `A_2^2 + A_1^2 B_2 - B_1^2 C_2 - 4 cos^2 th23 B_2 C_2 = 2 (+-) (2 cos th23 B_1 C_2 - A_2 A_1) sqrt(B_2)`
//! (working the signs through, the two `+-` of the paper's (8) are one sign), and squaring again the eighth-order
//! polynomial `L^2 - 4 M^2 B_2 = 0` in `t_1`, built here by exact polynomial arithmetic on the coefficient vectors.
//!
//! Every real root is found by [`crate::geometry::poly::real_roots`] (derivative-sequence isolation, double and close roots
//! included). For each root and both signs of (5) and (6), `t_2` and `t_3` follow; the squarings introduced
//! spurious roots, which eq. (4) rejects. The surviving triples are polished by Newton's method on the three
//! side equations written on the ray parameters `s_k` (`Q_k = c_k + s_k v_k`; these are independent of the
//! feet, hence well conditioned even when two lines are nearly parallel and their common perpendicular is far
//! away), points behind their rays (`s_k <= 0`) are rejected, and the pose comes from the three point pairs by the
//! Arun/Umeyama rigid fit ([`crate::geometry::rigid::fit_rigid`]).
//!
//! Degenerate configurations go to [`super::special_cases`]: three rays through one point (the perspective case,
//! P3P), a pair of parallel rays (partially parallel: the pair becomes `(l_1, l_2)`, `sin th12 = 0`, `B_2` is
//! constant and the polynomial is of degree four), rays in parallel planes and the linear pushbroom device (the
//! quartic of eq. 13-14), and the singular cases (collinear points, all rays parallel) which have infinitely many
//! solutions and give none here. [`np3p_with_case`] forces one of the solvers ([`Np3pCase`]).
//!
//! The problem is solved in a normalized frame (world points centred, both frames scaled by the inverse of the
//! longest side, device frame centred on the ray origins), so the result does not depend on the units.

use super::ray_geometry::{pose_on_rays, PARALLEL_SINE};
use super::special_cases::{self, Geometry3};
use crate::error::{Error, Result};
use crate::geometry::poly;
use crate::pose::{distinct_by, Pose};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// A root whose eq. (4) residual (normalized frame, squared lengths) exceeds this before polishing is spurious. The
/// octic's roots lose digits near double roots, so the bound is loose: Newton polishing and [`SIDE_TOLERANCE`]
/// reject the spurious roots it lets through (at 1e-3, 24 of 10^6 random problems lost their true pose).
const EQ4_PRE_TOLERANCE: f64 = 1e-1;
/// `B_2` or `C_2` down to minus this are clamped to zero (tangent roots); below, the root is not real.
const RADICAND_TOLERANCE: f64 = 1e-7;
/// The most solutions of an NP3P problem (the degree of the polynomial).
pub const MAX_NP3P_SOLUTIONS: usize = 8;

/// Which solver of Sections 3.1-3.2 [`np3p_with_case`] runs: `Auto` picks it from the detected geometry; the
/// others force one (and require its geometry).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Np3pCase {
    /// The case the geometry is detected as ([`special_cases::classify3`]).
    Auto,
    /// The eighth-order polynomial of Section 3.1 (any non-singular geometry).
    General,
    /// Case 1: two rays parallel (quartic through Section 3.1).
    PartiallyParallel,
    /// Case 2: the rays meet in one point (P3P).
    Perspective,
    /// Case 3: the rays lie in parallel planes (the quartic of eq. 13-14).
    ParallelPlanes,
    /// Case 4: the origins on one line crossing the parallel view planes (the quartic of eq. 13-14 in the motion
    /// line's parameterization).
    LinearPushbroom,
}

impl Np3pCase {
    /// Every case, `Auto` first.
    pub const ALL: &'static [Np3pCase] = &[
        Np3pCase::Auto,
        Np3pCase::General,
        Np3pCase::PartiallyParallel,
        Np3pCase::Perspective,
        Np3pCase::ParallelPlanes,
        Np3pCase::LinearPushbroom,
    ];

    /// The name the API and the Python bindings use.
    pub fn name(self) -> &'static str {
        match self {
            Np3pCase::Auto => "auto",
            Np3pCase::General => "general",
            Np3pCase::PartiallyParallel => "partially-parallel",
            Np3pCase::Perspective => "perspective",
            Np3pCase::ParallelPlanes => "parallel-planes",
            Np3pCase::LinearPushbroom => "linear-pushbroom",
        }
    }

    /// The case of a name (case-insensitive, `_` or `-`).
    pub fn from_name(name: &str) -> Result<Np3pCase> {
        let wanted = name.trim().to_ascii_lowercase().replace('_', "-");
        Np3pCase::ALL
            .iter()
            .copied()
            .find(|c| c.name() == wanted)
            .ok_or_else(|| Error::UnknownName {
                what: "NP3P case",
                name: name.to_string(),
                choices: Np3pCase::ALL.iter().map(|m| m.name()).collect(),
            })
    }
}

/// Every pose (0 to 8) that puts the three world points on the three rays `(origins[k], directions[k])`
/// (device frame, `s_k > 0`). Degenerate input (non-finite values, zero directions, collinear points, all rays
/// parallel) gives no pose; nothing here panics.
pub fn np3p(points: &[V3; 3], rays: (&[V3; 3], &[V3; 3])) -> Vec<Pose> {
    np3p_reporting(points, rays).0
}

/// [`np3p`] and the geometry it detected (which case of Sections 3.1-3.2 solved it).
pub fn np3p_reporting(points: &[V3; 3], rays: (&[V3; 3], &[V3; 3])) -> (Vec<Pose>, Geometry3) {
    np3p_with_case(points, rays, Np3pCase::Auto)
        .unwrap_or_else(|_| (Vec::new(), Geometry3::Invalid))
}

/// [`np3p_reporting`] with the solver forced to `case`; an `InvalidInput` error when the rays do not have the
/// geometry the case needs (e.g. `Perspective` on rays that do not meet in one point).
pub fn np3p_with_case(
    points: &[V3; 3],
    rays: (&[V3; 3], &[V3; 3]),
    case: Np3pCase,
) -> Result<(Vec<Pose>, Geometry3)> {
    let (origins, directions) = rays;
    let finite = |v: &V3| v.iter().all(|x| x.is_finite());
    if !(points.iter().all(finite) && origins.iter().all(finite) && directions.iter().all(finite)) {
        return Ok((Vec::new(), Geometry3::Invalid));
    }
    let Some(v) = unit3(directions) else {
        return Ok((Vec::new(), Geometry3::Invalid));
    };
    let longest = (points[0] - points[1])
        .norm()
        .max((points[0] - points[2]).norm())
        .max((points[1] - points[2]).norm());
    if !(longest > 0.0 && longest.is_finite()) {
        return Ok((Vec::new(), Geometry3::CollinearPoints));
    }
    // Normalized frame: world centred on the centroid, device centred on the mean origin, both scaled by 1/longest.
    let scale = 1.0 / longest;
    let cw = (points[0] + points[1] + points[2]) / 3.0;
    let cd = (origins[0] + origins[1] + origins[2]) / 3.0;
    let p = points.map(|x| (x - cw) * scale);
    let c = origins.map(|x| (x - cd) * scale);
    let geometry = special_cases::classify3(&p, &c, &v);
    let normalized = solve_case(&p, &c, &v, geometry, case)?;
    let poses = normalized
        .iter()
        .map(|q| Pose::new(q.rotation, q.translation / scale - q.rotation * cw + cd))
        .filter(|q| {
            q.rotation
                .iter()
                .chain(q.translation.iter())
                .all(|x| x.is_finite())
        })
        .collect();
    Ok((dedup(poses), geometry))
}

/// The solver of `case` (or of the detected `geometry` for `Auto`) on the normalized problem.
fn solve_case(
    p: &[V3; 3],
    c: &[V3; 3],
    v: &[V3; 3],
    geometry: Geometry3,
    case: Np3pCase,
) -> Result<Vec<Pose>> {
    if matches!(
        geometry,
        Geometry3::CollinearPoints | Geometry3::Orthographic | Geometry3::Invalid
    ) {
        return Ok(Vec::new());
    }
    let mismatch = |what: &str| {
        Err(Error::InvalidInput(format!(
            "NP3P case {:?} needs {what}, but the rays are {}",
            case.name(),
            geometry.label()
        )))
    };
    // The least parallel pair takes the role of (l_1, l_2) in the general solver.
    let sine = |i: usize, j: usize| v[i].cross(&v[j]).norm();
    let least_parallel = [(0, 1), (0, 2), (1, 2)]
        .into_iter()
        .max_by(|a, b| sine(a.0, a.1).total_cmp(&sine(b.0, b.1)))
        .unwrap_or((0, 1));
    Ok(match (case, geometry) {
        (Np3pCase::Auto, Geometry3::Perspective { centre })
        | (Np3pCase::Perspective, Geometry3::Perspective { centre }) => {
            special_cases::perspective3(p, c, v, &centre)
        }
        (Np3pCase::Perspective, _) => return mismatch("rays through one point"),
        (Np3pCase::Auto, Geometry3::PartiallyParallel { pair })
        | (Np3pCase::PartiallyParallel, Geometry3::PartiallyParallel { pair }) => {
            general(p, c, v, pair)
        }
        (Np3pCase::PartiallyParallel, _) => return mismatch("two parallel rays"),
        (Np3pCase::Auto, Geometry3::ParallelPlanes { normal }) => {
            special_cases::parallel_planes3(p, c, v, &normal)
        }
        (Np3pCase::Auto, Geometry3::LinearPushbroom { normal, motion }) => {
            special_cases::linear_pushbroom3(p, c, v, &normal, &motion)
        }
        (Np3pCase::ParallelPlanes, _) => match special_cases::coplanar_normal(v) {
            Some(normal) => special_cases::parallel_planes3(p, c, v, &normal),
            None => return mismatch("rays in parallel planes"),
        },
        (Np3pCase::LinearPushbroom, _) => {
            let line = special_cases::coplanar_normal(v)
                .and_then(|n| special_cases::motion_line(c, &n).map(|m| (n, m)));
            match line {
                Some((normal, motion)) => {
                    special_cases::linear_pushbroom3(p, c, v, &normal, &motion)
                }
                None => {
                    return mismatch(
                        "rays in parallel planes with their origins on a line crossing the planes",
                    )
                }
            }
        }
        (Np3pCase::Auto, _) | (Np3pCase::General, _) => general(p, c, v, least_parallel),
    })
}

fn unit3(d: &[V3; 3]) -> Option<[V3; 3]> {
    let mut out = [V3::zeros(); 3];
    for k in 0..3 {
        out[k] = d[k].try_normalize(1e-300)?;
    }
    Some(out)
}

/// The feet of the common perpendicular of the lines `c_i + s v_i` and `c_j + s v_j`: their parameters
/// `(s_i, s_j)`; for parallel lines the foot on `l_i` is `c_i` and the other its projection.
pub(crate) fn feet(ci: &V3, vi: &V3, cj: &V3, vj: &V3) -> (f64, f64) {
    let w = ci - cj;
    let b = vi.dot(vj);
    let (d, e) = (vi.dot(&w), vj.dot(&w));
    let denom = vi.cross(vj).norm_squared();
    if denom.sqrt() < PARALLEL_SINE {
        (0.0, e)
    } else {
        ((b * e - d) / denom, (e - b * d) / denom)
    }
}

/// Section 3.1 on the normalized problem with the lines relabelled so that `pair` is `(l_1, l_2)`.
///
/// One piece (about 90 lines) on purpose: it is Section 3.1's derivation as the paper writes it, eqs. (4)-(8) and
/// their back-substitution, every intermediate polynomial under the paper's name.
fn general(p: &[V3; 3], c: &[V3; 3], v: &[V3; 3], pair: (usize, usize)) -> Vec<Pose> {
    let third = 3 - pair.0 - pair.1;
    let order = [pair.0, pair.1, third];
    let (p1, p2, p3) = (p[order[0]], p[order[1]], p[order[2]]);
    let (c1, c2, c3) = (c[order[0]], c[order[1]], c[order[2]]);
    let (v1, v2, v3) = (v[order[0]], v[order[1]], v[order[2]]);
    let a2 = (p1 - p2).norm_squared();
    let b2 = (p1 - p3).norm_squared();
    let cc2 = (p2 - p3).norm_squared();
    // Feet (parameters along each line from its origin) of the three common perpendiculars.
    let (f12, f21) = feet(&c1, &v1, &c2, &v2);
    let (f13, f31) = feet(&c1, &v1, &c3, &v3);
    let (f23, f32) = feet(&c2, &v2, &c3, &v3);
    let dist = |ci: &V3, vi: &V3, fi: f64, cj: &V3, vj: &V3, fj: f64| {
        ((ci + vi * fi) - (cj + vj * fj)).norm_squared()
    };
    let d12s = dist(&c1, &v1, f12, &c2, &v2, f21);
    let d13s = dist(&c1, &v1, f13, &c3, &v3, f31);
    let d23s = dist(&c2, &v2, f23, &c3, &v3, f32);
    let (d1, d2, d3) = (f13 - f12, f23 - f21, f32 - f31);
    let (cos12, cos13, cos23) = (v1.dot(&v2), v1.dot(&v3), v2.dot(&v3));
    let (sin12s, sin13s) = (v1.cross(&v2).norm_squared(), v1.cross(&v3).norm_squared());
    // The paper's polynomials in t1 (eq. 7), lowest degree first.
    let big_b2 = [a2 - d12s, 0.0, -sin12s];
    let big_c2 = [b2 - d13s - sin13s * d1 * d1, 2.0 * sin13s * d1, -sin13s];
    let big_a = [-cos13 * d1 - d3, cos13];
    let big_b = [-d2, cos12];
    let a1 = poly::lin(2.0, &big_b, -2.0 * cos23, &big_a);
    let b1 = poly::lin(2.0 * cos23, &big_b, -2.0, &big_a);
    let mut a2p = poly::lin(
        1.0,
        &poly::mul(&big_a, &big_a),
        1.0,
        &poly::mul(&big_b, &big_b),
    );
    a2p = poly::lin(1.0, &a2p, -2.0 * cos23, &poly::mul(&big_a, &big_b));
    a2p = poly::lin(1.0, &a2p, 1.0, &poly::lin(1.0, &big_b2, 1.0, &big_c2));
    a2p[0] += d23s - cc2;
    // Eq. (8): L = 2 (+-) M sqrt(B2).
    let l = {
        let t1 = poly::mul(&a2p, &a2p);
        let t2 = poly::mul(&poly::mul(&a1, &a1), &big_b2);
        let t3 = poly::mul(&poly::mul(&b1, &b1), &big_c2);
        let t4 = poly::mul(&big_b2, &big_c2);
        let s = poly::lin(1.0, &t1, 1.0, &t2);
        let s = poly::lin(1.0, &s, -1.0, &t3);
        poly::lin(1.0, &s, -4.0 * cos23 * cos23, &t4)
    };
    let m = poly::lin(
        2.0 * cos23,
        &poly::mul(&b1, &big_c2),
        -1.0,
        &poly::mul(&a2p, &a1),
    );
    let octic = poly::lin(
        1.0,
        &poly::mul(&l, &l),
        -4.0,
        &poly::mul(&poly::mul(&m, &m), &big_b2),
    );
    let roots = poly::real_roots(&octic);
    let cs = [c1, c2, c3];
    let vs = [v1, v2, v3];
    let side2 = [a2, b2, cc2];
    let mut out = Vec::new();
    for t1 in roots {
        let rb = poly::eval(&big_b2, t1);
        let rc = poly::eval(&big_c2, t1);
        if rb < -RADICAND_TOLERANCE || rc < -RADICAND_TOLERANCE {
            continue;
        }
        let (sb, sc) = (rb.max(0.0).sqrt(), rc.max(0.0).sqrt());
        for sign2 in [1.0, -1.0] {
            for sign3 in [1.0, -1.0] {
                if (sign2 < 0.0 && sb == 0.0) || (sign3 < 0.0 && sc == 0.0) {
                    continue;
                }
                let t2 = t1 * cos12 + sign2 * sb; // eq. (5)
                let t3 = (t1 - d1) * cos13 + sign3 * sc; // eq. (6)
                let (x, y) = (t3 - d3, t2 - d2);
                let eq4 = x * x - 2.0 * x * y * cos23 + y * y - (cc2 - d23s);
                if eq4.is_nan() || eq4.abs() > EQ4_PRE_TOLERANCE * (1.0 + x * x + y * y) {
                    continue;
                }
                let s0 = [t1 + f12, t2 + f21, t3 + f31];
                out.extend(pose_on_rays(&[p1, p2, p3], &cs, &vs, &side2, s0));
            }
        }
    }
    out
}

/// Poses closer than 1e-9 (rotation angle, translation relative to its size) count as one.
pub(crate) fn dedup(poses: Vec<Pose>) -> Vec<Pose> {
    distinct_by(poses, 1e-9, |p| *p)
}
