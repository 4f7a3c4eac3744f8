//! The normalized direct linear transform on bearings.
//!
//! Y. I. Abdel-Aziz, H. M. Karara, "Direct linear transformation from comparator coordinates into object space
//! coordinates in close-range photogrammetry", ASP Symposium on Close-Range Photogrammetry, 1971; with the
//! normalization of R. Hartley, "In defense of the eight-point algorithm", IEEE TPAMI 19(6), 1997 (see also
//! Hartley & Zisserman, Multiple View Geometry, 2nd ed., Alg. 4.2 and 7.1).
//!
//! - Non-coplanar points (6 or more): the 3x4 matrix `P ~ [R | t]` from `b_i x P X_i = 0`. The world points are
//!   centred and scaled to mean distance sqrt(3); the bearings are rotated so that their mean points along +z,
//!   and Hartley's 2D similarity is applied to the resulting image coordinates (as a homogeneous map, so that it is
//!   valid for every bearing). Each point then gives two rows: the components of `P X_i` along two unit vectors
//!   orthogonal to its normalized bearing (the two independent rows of the cross product). `R` is the nearest
//!   rotation to the left 3x3 block with the sign that puts most points in front of the camera, and the scale is
//!   the mean singular value of that block.
//! - Coplanar points (4 or more): the plane is fitted by the principal axes of the centred points, the points are
//!   expressed in plane coordinates (scaled to mean distance sqrt(2)), and the homography
//!   `H ~ [r1 r2 t]` (calibrated: `K^-1 H`, here bearings) is found the same way; then `r3 = r1 x r2`, the nearest
//!   rotation of `[r1 r2 r3]` and the cheirality sign.
//!
//! - Nearly coplanar points (within the coplanarity threshold but not on one plane), 6 or more: both routes, and
//!   the pose with the lower angular cost (the homography is only approximate there, the 3x4 projection exact on
//!   noise-free data).
//!
//! The solver never fails: it returns no pose for degenerate input and at most one pose otherwise.

use crate::geometry::angular::bearing_cost;
use crate::geometry::frame::Frame;
use crate::geometry::shape::{is_coplanar, principal_axes};
use crate::geometry::tangent::{rotation_to_z, tangent_basis};
use crate::pose::{nearest_rotation, Pose};
use nalgebra::{DMatrix, Matrix3, Matrix3x4, SMatrix, SVector, SymmetricEigen, Vector3};

/// The DLT pose: the homography route for coplanar points (4+), the 3x4 projection otherwise (6+).
pub fn dlt(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    if !is_coplanar(points) {
        return dlt_general(points, bearings);
    }
    let planar = dlt_planar(points, bearings);
    let cost = |p: &Pose| bearing_cost(p, points, bearings);
    match (planar.first(), dlt_general(points, bearings).first()) {
        (Some(h), Some(g)) if cost(g) < cost(h) => vec![*g],
        (None, Some(g)) => vec![*g],
        _ => planar,
    }
}

/// The unit eigenvector of the smallest eigenvalue of a symmetric matrix.
fn smallest_eigenvector<const N: usize>(ata: SMatrix<f64, N, N>) -> Option<SVector<f64, N>> {
    if !ata.iter().all(|v| v.is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::new(DMatrix::from_column_slice(N, N, ata.as_slice()));
    let k = eig.eigenvalues.imin();
    Some(SVector::<f64, N>::from_iterator(
        eig.eigenvectors.column(k).iter().copied(),
    ))
}

/// The homogeneous image normalization `N = T Q` (rotation of the mean bearing onto +z, then Hartley's
/// similarity of the image coordinates) and the normalized unit bearings `N b_i / |N b_i|`.
fn normalize_bearings(bearings: &[Vector3<f64>]) -> Option<(Matrix3<f64>, Vec<Vector3<f64>>)> {
    let unit: Vec<Vector3<f64>> = bearings.iter().map(|b| b.normalize()).collect();
    let mean = unit.iter().sum::<Vector3<f64>>();
    let q = if mean.norm() > 1e-9 * unit.len() as f64 {
        rotation_to_z(&mean.normalize())
    } else {
        Matrix3::identity()
    };
    // Hartley's similarity over the image points that are well in front after the rotation.
    let front: Vec<(f64, f64)> = unit
        .iter()
        .map(|b| q * b)
        .filter(|b| b.z > 0.1)
        .map(|b| (b.x / b.z, b.y / b.z))
        .collect();
    let mut t = Matrix3::identity();
    if !front.is_empty() {
        let m = front.len() as f64;
        let (cx, cy) = front
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / m, a.1 + p.1 / m));
        let md = front
            .iter()
            .map(|p| (p.0 - cx).hypot(p.1 - cy))
            .sum::<f64>()
            / m;
        if md > 1e-300 {
            let s = std::f64::consts::SQRT_2 / md;
            t = Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0);
        }
    }
    let map = t * q;
    let normalized: Option<Vec<Vector3<f64>>> = unit
        .iter()
        .map(|b| {
            (map * b)
                .try_normalize(0.0)
                .filter(|v| v.iter().all(|c| c.is_finite()))
        })
        .collect();
    Some((map, normalized?))
}

/// The cheirality sign: +1 when most points have positive depth `b_i . v_i`, else -1.
fn majority_sign(depths: impl Iterator<Item = f64>) -> f64 {
    let balance: i64 = depths
        .map(|d| {
            if d > 0.0 {
                1
            } else if d < 0.0 {
                -1
            } else {
                0
            }
        })
        .sum();
    if balance >= 0 {
        1.0
    } else {
        -1.0
    }
}

/// The non-coplanar DLT (6 or more points).
pub fn dlt_general(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    if points.len() != bearings.len() || points.len() < 6 {
        return Vec::new();
    }
    solve_general(points, bearings).into_iter().collect()
}

fn solve_general(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Option<Pose> {
    let sim = Frame::normalizing(points, 3f64.sqrt())?;
    let xs = sim.apply_all(points);
    let (map, nb) = normalize_bearings(bearings)?;
    // Normal equations of the 2n x 12 system, accumulated row by row (unknowns: P row-major).
    let mut ata = SMatrix::<f64, 12, 12>::zeros();
    for (x, b) in xs.iter().zip(&nb) {
        let xh = x.push(1.0);
        let (u1, u2) = tangent_basis(b);
        for u in [u1, u2] {
            let mut row = SVector::<f64, 12>::zeros();
            for r in 0..3 {
                for c in 0..4 {
                    row[4 * r + c] = u[r] * xh[c];
                }
            }
            ata += row * row.transpose();
        }
    }
    let p = smallest_eigenvector(ata)?;
    let pn = Matrix3x4::from_row_slice(p.as_slice());
    // Undo the image normalization: P_n = N^-1 P''.
    let p = map.try_inverse()? * pn;
    let sign = majority_sign(
        xs.iter()
            .zip(bearings)
            .map(|(x, b)| b.dot(&(p * x.push(1.0)))),
    );
    let p = p * sign;
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into();
    let scale = m.singular_values().sum() / 3.0;
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let r = nearest_rotation(&m);
    let t = p.column(3) / scale;
    Some(sim.pose_to_original(&Pose::new(r, t)))
}

/// The coplanar DLT through the homography of the plane (4 or more points).
pub fn dlt_planar(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Vec<Pose> {
    if points.len() != bearings.len() || points.len() < 4 {
        return Vec::new();
    }
    solve_planar(points, bearings).into_iter().collect()
}

fn solve_planar(points: &[Vector3<f64>], bearings: &[Vector3<f64>]) -> Option<Pose> {
    let (centroid, variances, axes) = principal_axes(points)?;
    if variances[1].is_nan() || variances[1] <= 0.0 {
        return None;
    }
    // Plane coordinates a_i = scale * (e1, e2) . (X_i - c), scaled to mean distance sqrt(2).
    let planar: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let d = p - centroid;
            (axes.column(0).dot(&d), axes.column(1).dot(&d))
        })
        .collect();
    let md = planar.iter().map(|a| a.0.hypot(a.1)).sum::<f64>() / planar.len() as f64;
    if md.is_nan() || md <= 0.0 {
        return None;
    }
    let scale = std::f64::consts::SQRT_2 / md;
    let (map, nb) = normalize_bearings(bearings)?;
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (a, b) in planar.iter().zip(&nb) {
        let xh = Vector3::new(a.0 * scale, a.1 * scale, 1.0);
        let (u1, u2) = tangent_basis(b);
        for u in [u1, u2] {
            let mut row = SVector::<f64, 9>::zeros();
            for r in 0..3 {
                for c in 0..3 {
                    row[3 * r + c] = u[r] * xh[c];
                }
            }
            ata += row * row.transpose();
        }
    }
    let h = smallest_eigenvector(ata)?;
    let h = map.try_inverse()? * Matrix3::from_row_slice(h.as_slice());
    let sign = majority_sign(
        planar
            .iter()
            .zip(bearings)
            .map(|(a, b)| b.dot(&(h * Vector3::new(a.0 * scale, a.1 * scale, 1.0)))),
    );
    let h = h * sign;
    let (h1, h2, h3): (Vector3<f64>, Vector3<f64>, Vector3<f64>) =
        (h.column(0).into(), h.column(1).into(), h.column(2).into());
    let mu = (h1.norm() * h2.norm()).sqrt();
    if !(mu > 0.0 && mu.is_finite()) {
        return None;
    }
    let (r1, r2) = (h1 / mu, h2 / mu);
    // H ~ [R e1, R e2, t'] with t' = scale (R c + t), e_k the plane axes: R' = R W with W = axes.
    let r_plane = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]));
    let r = r_plane * axes.transpose();
    let sim = Frame::central(centroid, scale);
    Some(sim.pose_to_original(&Pose::new(r, h3 / mu)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::rotation_angle;
    use crate::rng::Rng;

    fn scene(
        rng: &mut Rng,
        n: usize,
        planar: bool,
    ) -> (Pose, Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
        let pose = Pose::from_center(rng.rotation(), Vector3::zeros());
        let axis = pose.rotation.transpose() * Vector3::z();
        let centre = axis * 8.0;
        let tilt = rng.rotation();
        let points: Vec<_> = (0..n)
            .map(|_| {
                let z = if planar {
                    0.0
                } else {
                    rng.uniform_in(-2.0, 2.0)
                };
                centre
                    + tilt * Vector3::new(rng.uniform_in(-2.0, 2.0), rng.uniform_in(-2.0, 2.0), z)
            })
            .collect();
        let pose = Pose::from_center(pose.rotation, Vector3::new(1.0, -2.0, 0.5));
        let points: Vec<_> = points
            .iter()
            .map(|p| p + Vector3::new(1.0, -2.0, 0.5))
            .collect();
        let bearings = points
            .iter()
            .map(|p| pose.transform(p).normalize())
            .collect();
        (pose, points, bearings)
    }

    #[test]
    fn exact_on_both_routes() {
        let mut rng = Rng::new(11);
        for planar in [false, true] {
            for n in [4, 6, 7, 20] {
                let (pose, pts, bs) = scene(&mut rng, n, planar);
                let sols = dlt(&pts, &bs);
                if !planar && n < 6 {
                    assert!(sols.is_empty());
                    continue;
                }
                assert_eq!(sols.len(), 1, "planar {planar} n {n}");
                assert!(
                    rotation_angle(&sols[0].rotation, &pose.rotation) < 1e-10,
                    "planar {planar} n {n}"
                );
                assert!((sols[0].center() - pose.center()).norm() < 1e-9 * pose.center().norm());
            }
        }
    }

    #[test]
    fn degenerate_input_gives_no_pose() {
        let p = vec![Vector3::new(1.0, 2.0, 3.0); 8];
        let b = vec![Vector3::z(); 8];
        assert!(dlt(&p, &b).is_empty());
        assert!(dlt(&p[..3], &b[..3]).is_empty());
        let nan = vec![Vector3::new(f64::NAN, 0.0, 1.0); 8];
        assert!(dlt(&nan, &b).is_empty());
    }
}
