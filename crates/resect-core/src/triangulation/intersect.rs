//! Forward intersection (spatial intersection): the 3D point seen in two or more posed images, by least squares
//! on the image residuals, with its covariance and a test of every observation. The classical photogrammetric
//! method (e.g. K. Kraus, "Photogrammetry", vol. 1, de Gruyter 2007, Section 4.5; W. Foerstner, B. P. Wrobel,
//! "Photogrammetric computer vision", Springer 2016, Section 13.3.3 for the point, Section 4.6 for the tests).
//!
//! A [`Sighting`] is one observation of the point: a pixel of a central camera, or a ray `(origin, direction)` of a
//! generalized device, in the frame of a pose world -> camera (device) with, optionally, the pose's covariance in
//! the `(w, C)` parametrization of [`crate::estimate::precision`] (left rotation increment, centre).
//!
//! Model. With `p = R (X - C)` the point in the camera frame, the residual is the pixel `project(p) - pixel`, or
//! for a ray the tangent-plane angular error of `p - origin` against the direction (radians). Each residual has
//! the covariance `S_i = sigma_i^2 I + A_i S_pose,i A_i^T` (`A_i` its Jacobian with respect to the pose), so an
//! uncertain pose weighs its observation down. Gauss-Newton on `sum r_i^T S_i^-1 r_i` from the linear
//! least-squares point of the world rays gives `X` and its covariance `N^-1`, `N = sum B_i^T S_i^-1 B_i` (`B_i`
//! the Jacobian with respect to `X`).
//!
//! Outlier test (data snooping, Baarda 1968, with the full 2-vector of an observation): the residual of a used
//! observation has the covariance `Q_i = S_i - B_i N^-1 B_i^T`; its statistic `T_i = r_i^T Q_i^+ r_i` follows
//! chi-square with `rank Q_i` degrees of freedom under the null hypothesis. The observation with the smallest
//! p-value (the largest Wilson-Hilferty normal deviate of `T_i`) is flagged when `T_i > chi2_{1 - alpha}(rank Q_i)`, removed while three or more remain, and the point is
//! refitted; with two observations left (redundancy 1) an outlier cannot be told from its partner and both are
//! flagged. A flagged observation's statistic is against the prediction covariance `S_i + B_i N^-1 B_i^T`.

use crate::camera::CameraModel;
use crate::error::{Error, Result};
use crate::geometry::tangent::tangent_basis;
use crate::pose::Pose;
use crate::stats::chi_square_quantile;
use nalgebra::{Matrix2, Matrix2x3, Matrix2x6, Matrix3, Matrix3x6, Matrix6, Vector2, Vector3};

type V3 = Vector3<f64>;

/// What one image observed of the point.
#[derive(Clone, Copy)]
pub enum Observed<'a> {
    /// A pixel of a central camera.
    Pixel {
        /// The camera model.
        camera: &'a dyn CameraModel,
        /// The pixel.
        pixel: Vector2<f64>,
        /// The pixel noise per coordinate (px).
        sigma_px: f64,
    },
    /// A ray of a generalized device, in the device frame.
    Ray {
        /// The ray's origin.
        origin: V3,
        /// The ray's direction (any positive length).
        direction: V3,
        /// The angular noise per tangent axis (radians).
        sigma_rad: f64,
    },
}

/// One observation of the point from a posed image.
#[derive(Clone, Copy)]
pub struct Sighting<'a> {
    /// The pose world -> camera (device) of the image.
    pub pose: Pose,
    /// Its covariance in `(w, C)` (rotation increment, centre), or `None` for an error-free pose.
    pub pose_covariance: Option<Matrix6<f64>>,
    /// The observation.
    pub observed: Observed<'a>,
}

/// Options of [`intersect`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntersectOptions {
    /// Significance level of the outlier test (default 0.001).
    pub significance: f64,
    /// Gauss-Newton iterations at most (default 20).
    pub max_iterations: usize,
}

impl Default for IntersectOptions {
    fn default() -> Self {
        Self {
            significance: 0.001,
            max_iterations: 20,
        }
    }
}

/// An intersected point.
#[derive(Debug, Clone, PartialEq)]
pub struct IntersectedPoint {
    /// The point (world frame).
    pub point: V3,
    /// Its covariance (world units squared).
    pub covariance: Matrix3<f64>,
    /// The residual of every sighting at the point (pixels, or radians for rays).
    pub residuals: Vec<Vector2<f64>>,
    /// The test statistic of every sighting (see the module's documentation).
    pub statistics: Vec<f64>,
    /// The degrees of freedom of every sighting's test.
    pub test_dof: Vec<usize>,
    /// Whether each sighting is flagged as an outlier (and left out of the point).
    pub outlier: Vec<bool>,
    /// Residual components of the used sightings minus 3.
    pub redundancy: usize,
    /// `sum r^T S^-1 r` over the used sightings: chi-square with `redundancy` degrees of freedom.
    pub chi_square: f64,
}

/// The residual of a sighting at `x`, its Jacobian with respect to `x` and to the pose `(w, C)`; `None` when the
/// point cannot be imaged (behind the camera or its ray).
fn residual(s: &Sighting<'_>, x: &V3) -> Option<(Vector2<f64>, Matrix2x3<f64>, Matrix2x6<f64>)> {
    let r = s.pose.rotation;
    let p = r * (x - s.pose.center());
    let mut dp_dpose = Matrix3x6::zeros();
    dp_dpose
        .fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-p.cross_matrix()));
    dp_dpose.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-r));
    let (res, dr_dp) = match s.observed {
        Observed::Pixel { camera, pixel, .. } => {
            let (px, j) = camera.project_with_jacobian(&p)?;
            (px - pixel, j)
        }
        Observed::Ray {
            origin, direction, ..
        } => {
            let v = direction.normalize();
            let d = p - origin;
            let q = v.dot(&d);
            if !q.is_finite() || q <= 0.0 {
                return None;
            }
            let (u1, u2) = tangent_basis(&v);
            let (a1, a2) = (u1.dot(&d), u2.dot(&d));
            let d1 = u1 / q - v * (a1 / (q * q));
            let d2 = u2 / q - v * (a2 / (q * q));
            (
                Vector2::new(a1 / q, a2 / q),
                Matrix2x3::from_rows(&[d1.transpose(), d2.transpose()]),
            )
        }
    };
    (res.iter().chain(dr_dp.iter()).all(|v| v.is_finite()))
        .then(|| (res, dr_dp * r, dr_dp * dp_dpose))
}

fn sigma_of(s: &Sighting<'_>) -> f64 {
    match s.observed {
        Observed::Pixel { sigma_px, .. } => sigma_px,
        Observed::Ray { sigma_rad, .. } => sigma_rad,
    }
}

/// The covariance of a sighting's residual: `sigma^2 I + A S_pose A^T`.
fn observation_covariance(s: &Sighting<'_>, a: &Matrix2x6<f64>) -> Matrix2<f64> {
    let sigma = sigma_of(s);
    let mut c = Matrix2::identity() * (sigma * sigma);
    if let Some(cp) = &s.pose_covariance {
        c += a * cp * a.transpose();
    }
    c
}

/// The world ray (origin, unit direction) of a sighting.
fn world_ray(s: &Sighting<'_>) -> Result<(V3, V3)> {
    let rt = s.pose.rotation.transpose();
    let c = s.pose.center();
    match s.observed {
        Observed::Pixel { camera, pixel, .. } => {
            let b = camera.unproject(&pixel).map_err(|e| {
                Error::InvalidInput(format!(
                    "pixel ({}, {}) cannot be unprojected ({e:?})",
                    pixel.x, pixel.y
                ))
            })?;
            Ok((c, rt * b))
        }
        Observed::Ray {
            origin, direction, ..
        } => Ok((rt * origin + c, (rt * direction).normalize())),
    }
}

/// The point closest to all rays in the least-squares sense: `sum (I - d d^T)(X - o) = 0`.
fn linear_point(rays: &[(V3, V3)]) -> Result<V3> {
    let (mut a, mut b) = (Matrix3::zeros(), V3::zeros());
    for (o, d) in rays {
        let m = Matrix3::identity() - d * d.transpose();
        a += m;
        b += m * o;
    }
    let eig = nalgebra::SymmetricEigen::new(a).eigenvalues;
    if eig.min() <= 1e-12 * eig.max() {
        return Err(Error::Degenerate(
            "the rays of the point are parallel (all images see it from the same direction); an intersection \
             needs two images with different viewing directions"
                .into(),
        ));
    }
    a.try_inverse()
        .map(|inv| inv * b)
        .ok_or_else(|| Error::Degenerate("the rays of the point do not determine it".into()))
}

/// A Gauss-Newton fit on the used sightings from `start`: the point and the inverse normal matrix.
fn fit(
    sightings: &[Sighting<'_>],
    used: &[bool],
    start: V3,
    options: &IntersectOptions,
) -> Result<(V3, Matrix3<f64>)> {
    let mut x = start;
    let scale = 1.0
        + sightings
            .iter()
            .map(|s| (x - s.pose.center()).norm())
            .fold(0.0, f64::max);
    for _ in 0..options.max_iterations.max(1) {
        let (mut n, mut g) = (Matrix3::zeros(), V3::zeros());
        for (s, _) in sightings.iter().zip(used).filter(|(_, &u)| u) {
            let (r, b, a) = residual(s, &x).ok_or_else(behind)?;
            let w = observation_covariance(s, &a).try_inverse().ok_or_else(|| {
                Error::Degenerate("an observation has a singular covariance".into())
            })?;
            n += b.transpose() * w * b;
            g += b.transpose() * w * r;
        }
        let inv = crate::geometry::spd::invert_equilibrated(&n).ok_or_else(|| {
            Error::Degenerate(
                "the observations of the point do not determine it (singular normal matrix)".into(),
            )
        })?;
        let step = -(inv * g);
        x += step;
        if step.norm() <= 1e-13 * scale {
            break;
        }
    }
    let mut n = Matrix3::zeros();
    for (s, _) in sightings.iter().zip(used).filter(|(_, &u)| u) {
        let (_, b, a) = residual(s, &x).ok_or_else(behind)?;
        let w = observation_covariance(s, &a)
            .try_inverse()
            .unwrap_or_else(Matrix2::zeros);
        n += b.transpose() * w * b;
    }
    let inv = crate::geometry::spd::invert_equilibrated(&n).ok_or_else(|| {
        Error::Degenerate("singular normal matrix at the intersected point".into())
    })?;
    Ok((x, inv))
}

fn behind() -> Error {
    Error::NoSolution(
        "the intersected point lies behind one of the cameras (or outside its model's domain); check the \
         observations and the poses"
            .into(),
    )
}

/// The normal deviate of a chi-square value (Wilson & Hilferty 1931): increasing as the p-value falls, comparable
/// across degrees of freedom, and without the underflow of the p-value of a gross error.
fn wilson_hilferty_z(t: f64, dof: usize) -> f64 {
    if dof == 0 {
        return f64::NEG_INFINITY;
    }
    let k = dof as f64;
    let v = 2.0 / (9.0 * k);
    ((t / k).cbrt() - (1.0 - v)) / v.sqrt()
}

/// `r^T Q^+ r` and the rank of the symmetric 2 x 2 `Q` (eigenvalues below 1e-9 of the largest count as zero).
fn pseudo_inverse_statistic(q: &Matrix2<f64>, r: &Vector2<f64>) -> (f64, usize) {
    let e = nalgebra::SymmetricEigen::new(*q);
    let top = e.eigenvalues.max().max(0.0);
    let (mut t, mut rank) = (0.0, 0);
    for k in 0..2 {
        let lambda = e.eigenvalues[k];
        if lambda > 1e-9 * top && lambda > 0.0 {
            let c = e.eigenvectors.column(k).dot(r);
            t += c * c / lambda;
            rank += 1;
        }
    }
    (t, rank)
}

/// At least two sightings, a significance in (0, 1), positive finite sigmas and finite pose covariances.
fn check_sightings(sightings: &[Sighting<'_>], options: &IntersectOptions) -> Result<()> {
    let k = sightings.len();
    if k < 2 {
        return Err(Error::InvalidInput(format!(
            "an intersection needs the point in at least 2 images, got {k}"
        )));
    }
    if !(options.significance > 0.0 && options.significance < 1.0) {
        return Err(Error::InvalidInput(format!(
            "significance must be in (0, 1), got {}",
            options.significance
        )));
    }
    for s in sightings {
        let sigma = sigma_of(s);
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(Error::InvalidInput(format!(
                "the sigma of an observation must be finite and > 0, got {sigma}"
            )));
        }
        if let Some(c) = &s.pose_covariance {
            if !c.iter().all(|v| v.is_finite()) {
                return Err(Error::InvalidInput(
                    "a pose covariance is not finite".into(),
                ));
            }
        }
    }
    Ok(())
}

/// The test of every observation of the point `x` (covariance `n_inv`) at `significance`: its residual, the
/// statistic, its degrees of freedom, the p-value, whether it is flagged, and the residual's covariance. A used
/// observation's residual covariance is reduced by the point's spread, a left-out one's increased by it.
#[allow(clippy::type_complexity)]
fn observation_tests(
    sightings: &[Sighting<'_>],
    used: &[bool],
    x: &Vector3<f64>,
    n_inv: &Matrix3<f64>,
    significance: f64,
) -> Result<Vec<(Vector2<f64>, f64, usize, f64, bool, Matrix2<f64>)>> {
    let mut tests = Vec::with_capacity(sightings.len());
    for (i, s) in sightings.iter().enumerate() {
        let (r, b, a) = residual(s, x).ok_or_else(behind)?;
        let cov = observation_covariance(s, &a);
        let spread = b * n_inv * b.transpose();
        let q = if used[i] { cov - spread } else { cov + spread };
        let (t, dof) = pseudo_inverse_statistic(&q, &r);
        let p_value = wilson_hilferty_z(t, dof);
        let flagged = dof > 0 && t > chi_square_quantile(1.0 - significance, dof as f64);
        tests.push((r, t, dof, p_value, flagged, cov));
    }
    Ok(tests)
}

/// The point seen by two or more sightings, with its covariance, residuals and outlier flags.
pub fn intersect(
    sightings: &[Sighting<'_>],
    options: &IntersectOptions,
) -> Result<IntersectedPoint> {
    check_sightings(sightings, options)?;
    let k = sightings.len();
    let rays = sightings
        .iter()
        .map(world_ray)
        .collect::<Result<Vec<_>>>()?;
    let start = linear_point(&rays)?;
    let mut used = vec![true; k];
    let mut outlier = vec![false; k];
    loop {
        let (x, n_inv) = fit(sightings, &used, start, options)?;
        let tests = observation_tests(sightings, &used, &x, &n_inv, options.significance)?;
        let used_count = used.iter().filter(|&&u| u).count();
        let worst = (0..k)
            .filter(|&i| used[i] && tests[i].4)
            .max_by(|&a, &b| tests[a].3.total_cmp(&tests[b].3));
        match worst {
            Some(i) if used_count >= 3 => {
                used[i] = false;
                outlier[i] = true;
                continue;
            }
            _ => {}
        }
        for i in 0..k {
            if used[i] && tests[i].4 {
                outlier[i] = true;
            }
            if !used[i] {
                outlier[i] = tests[i].4 || outlier[i];
            }
        }
        let chi_square = (0..k)
            .filter(|&i| used[i])
            .map(|i| {
                let (r, cov) = (tests[i].0, tests[i].5);
                cov.try_inverse()
                    .map_or(0.0, |w| (r.transpose() * w * r)[(0, 0)])
            })
            .sum();
        return Ok(IntersectedPoint {
            point: x,
            covariance: n_inv,
            residuals: tests.iter().map(|t| t.0).collect(),
            statistics: tests.iter().map(|t| t.1).collect(),
            test_dof: tests.iter().map(|t| t.2).collect(),
            outlier,
            redundancy: 2 * used_count - 3,
            chi_square,
        });
    }
}
