//! Robust pose from a planar target (RPP): G. Schweighofer, A. Pinz, "Robust pose estimation from a planar
//! target", IEEE TPAMI 28(12):2024-2030, 2006.
//!
//! A planar target seen in perspective has, in general, two local minima of the object-space error of Lu, Hager
//! & Mjolsness ([`super::oi`], eq. 17 there): the tilt of the plane towards the line of sight and its mirror
//! image, which the image tells apart only through perspective effects. RPP:
//! 1. finds a first pose `(R_1, t_1)` by orthogonal iteration (here from OI's weak-perspective start);
//! 2. expresses the camera frame so that the line of sight to the target is its z axis (the paper's rotation
//!    `R_t`, Section 3) and decomposes the rotation so that the tilt of the plane is a rotation `R_y(beta)` about an
//!    axis perpendicular to the line of sight and to the plane normal (Section 3). With the other angles fixed
//!    at those of `R_1` this is `R(beta) = Rot(a, beta) R_1`, `a = (line of sight) x (plane normal)`;
//! 3. writes the error with the optimal translation `t(R)` (eq. 20 of Lu et al.), which is quadratic in the
//!    entries of `R` (`E = vec(R)^T M vec(R)`), as a function of `tau = tan(beta / 2)`:
//!    `E(tau) = q(tau) / (1 + tau^2)^2` with `q` of degree 4 (Section 3.2), whose stationary points are the real
//!    roots of the degree-4 polynomial `q'(tau) (1 + tau^2) - 4 tau q(tau)` (the `tau^5` terms cancel);
//! 4. takes every local minimum other than the first pose (`tau = 0`) as the start of a second orthogonal
//!    iteration (Section 3.3), and returns both poses, the lower object-space error first.
//!
//! RPP is meant for coplanar points; the plane is that of the two largest principal axes of the points. The
//! paper's own derivation works on Euler angles of `R_t R_1`; the form above is the same one-parameter family
//! (rotating `R_y(beta)` with the other two angles fixed is a rotation about the tilt axis) written without the
//! decomposition.

use super::oi::{
    oi_from_with, report, weak_perspective_rotation, LinesOfSight, OiOptions, OiResult,
};
use crate::geometry::poly;
use crate::geometry::shape::principal_axes;
use crate::geometry::tangent::tangent_basis;
use crate::pose::{matrix_from_rvec, rotation_angle, Pose};
use crate::report::{Stat, Stats};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Tilt changes (rad) below this are the first pose itself.
const MIN_TILT_CHANGE: f64 = 1e-5;
/// Roots with `|tau|` beyond this (tilts near 180 deg: the plane seen from behind) are ignored.
const MAX_TAU: f64 = 1e6;

type Matrix9 = SMatrix<f64, 9, 9>;
type Matrix3x9 = SMatrix<f64, 3, 9>;
type Vector9 = SVector<f64, 9>;

/// The RPP poses (one or two; none on degenerate input), lower object-space error first.
pub fn rpp(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    rpp_with(points, bearings, &OiOptions::default())
        .into_iter()
        .map(|r| r.pose)
        .collect()
}

/// The RPP poses with their OI reports, lower object-space error first.
pub fn rpp_with(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    options: &OiOptions,
) -> Vec<OiResult> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    let Some(r0) = weak_perspective_rotation(points, bearings) else {
        return Vec::new();
    };
    let Some(first) = oi_from_with(points, bearings, &r0, options) else {
        return Vec::new();
    };
    let mut results = vec![first];
    for start in tilt_minima(points, bearings, &first.pose) {
        if let Some(second) = oi_from_with(points, bearings, &start, options) {
            results.push(second);
        }
    }
    results.retain(|r| r.objective.is_finite());
    results.sort_by(|a, b| a.objective.total_cmp(&b.objective));
    let mut distinct: Vec<OiResult> = Vec::with_capacity(results.len());
    for r in results {
        let scale = 1.0 + r.pose.center().norm();
        if !distinct.iter().any(|d| {
            rotation_angle(&d.pose.rotation, &r.pose.rotation) < 1e-9
                && (d.pose.center() - r.pose.center()).norm() < 1e-9 * scale
        }) {
            distinct.push(r);
        }
    }
    distinct
}

/// The rotations at the local minima of the object-space error along the tilt of `pose` (step 3), other than
/// `pose` itself.
pub fn tilt_minima(
    points: &[Vector3<f64>],
    bearings: &[Vector3<f64>],
    pose: &Pose,
) -> Vec<Matrix3<f64>> {
    let Some(lines) = LinesOfSight::new(bearings) else {
        return Vec::new();
    };
    let Some((centroid, _, axes)) = principal_axes(points) else {
        return Vec::new();
    };
    let r1 = pose.rotation;
    let normal = r1 * axes.column(2);
    let sight = pose.transform(&centroid);
    if sight.norm().is_nan() || sight.norm() <= 0.0 || !sight.iter().all(|v| v.is_finite()) {
        return Vec::new();
    }
    let sight = sight.normalize();
    // The tilt axis: perpendicular to the line of sight and to the plane normal (the paper's y axis after R_t);
    // any perpendicular to the line of sight for a fronto-parallel plane.
    let cross = sight.cross(&normal);
    let axis = if cross.norm() > 1e-9 {
        cross.normalize()
    } else {
        tangent_basis(&sight).0
    };
    // (1 + tau^2) Rot(a, beta) = I + 2 tau K + tau^2 (I + 2 K^2), K = [a]_x, tau = tan(beta / 2).
    let k = axis.cross_matrix();
    let vec9 = |m: Matrix3<f64>| Vector9::from_column_slice(m.as_slice());
    let a2 = vec9((Matrix3::identity() + k * k * 2.0) * r1);
    let a1 = vec9(k * r1 * 2.0);
    let a0 = vec9(r1);
    let m = object_space_form(&lines, points);
    let form = |x: &Vector9, y: &Vector9| x.dot(&(m * y));
    // q(tau) = c4 tau^4 + c3 tau^3 + c2 tau^2 + c1 tau + c0.
    let c4 = form(&a2, &a2);
    let c3 = 2.0 * form(&a2, &a1);
    let c2 = form(&a1, &a1) + 2.0 * form(&a2, &a0);
    let c1 = 2.0 * form(&a1, &a0);
    let c0 = form(&a0, &a0);
    // q'(1 + tau^2) - 4 tau q, lowest degree first.
    let stationary = [
        c1,
        2.0 * c2 - 4.0 * c0,
        3.0 * (c3 - c1),
        4.0 * c4 - 2.0 * c2,
        -c3,
    ];
    let slope = poly::derivative(&stationary);
    poly::real_roots(&stationary)
        .into_iter()
        .filter(|&tau| tau.abs() < MAX_TAU && poly::eval(&slope, tau) > 0.0)
        .map(|tau| 2.0 * tau.atan())
        .filter(|beta| beta.abs() > MIN_TILT_CHANGE)
        .map(|beta| matrix_from_rvec(&(axis * beta)) * r1)
        .collect()
}

/// `M` with `E(R, t(R)) = vec(R)^T M vec(R)` (column-major `vec`): the residual of point i is
/// `(I - V_i)(P_i + T) vec(R)` with `R p_i = P_i vec(R)` and `t(R) = T vec(R)` (eq. 20 of Lu et al.).
fn object_space_form(lines: &LinesOfSight, points: &[Vector3<f64>]) -> Matrix9 {
    let identity = Matrix3::<f64>::identity();
    let lift = |p: &Vector3<f64>| {
        let mut out = Matrix3x9::zeros();
        for j in 0..3 {
            out.fixed_view_mut::<3, 3>(0, 3 * j)
                .copy_from(&(identity * p[j]));
        }
        out
    };
    let lifted: Vec<Matrix3x9> = points.iter().map(lift).collect();
    let mut sum = Matrix3x9::zeros();
    for (v, l) in lines.projections.iter().zip(&lifted) {
        sum += (v - identity) * l;
    }
    let translation = lines.factor * sum;
    let mut m = Matrix9::zeros();
    for (v, l) in lines.projections.iter().zip(&lifted) {
        let a = (identity - v) * (l + translation);
        m += a.transpose() * a;
    }
    m
}

/// The RPP poses and the report of the best (`minima`: how many distinct minima were found, then the best
/// pose's OI `iterations`, `objective`, `converged`), as the entry point reports it.
pub fn solve_reporting(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> (Vec<Pose>, Stats) {
    let results = rpp_with(points, bearings, &OiOptions::default());
    let mut stats: Stats = vec![("minima", Stat::Count(results.len()))];
    if let Some(best) = results.first() {
        stats.extend(report(best));
    }
    (results.into_iter().map(|r| r.pose).collect(), stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quadratic_form_is_the_object_space_error() {
        let mut rng = crate::rng::Rng::new(5);
        let pose = Pose::new(rng.rotation(), Vector3::new(0.1, 0.2, 5.0));
        let points: Vec<_> = (0..6)
            .map(|_| Vector3::new(rng.normal(), rng.normal(), 0.0))
            .collect();
        let bearings: Vec<_> = points
            .iter()
            .map(|p| {
                (pose.transform(p) + Vector3::new(rng.normal(), rng.normal(), 0.0) * 0.01)
                    .normalize()
            })
            .collect();
        let lines = LinesOfSight::new(&bearings).unwrap();
        let m = object_space_form(&lines, &points);
        let r = rng.rotation();
        let t = lines.translation(&r, &points);
        let v = Vector9::from_column_slice(r.as_slice());
        let direct = lines.objective(&r, &t, &points);
        assert!((v.dot(&(m * v)) - direct).abs() < 1e-10 * (1.0 + direct));
    }
}
