//! Stereo with posed generalized devices (Chen & Chang 2004, "On pose recovery for generalized visual sensors",
//! IEEE TPAMI 26(7), Section 6.2): once two devices are posed, a point seen by both is the point nearest to its
//! two rays ([`triangulate`], [`triangulate_many`] for any number of rays), and the correspondences of a pixel of
//! one device lie on its *matching curve* in the other ([`matching_curve`]), the nonperspective counterpart of
//! the epipolar line.
//!
//! Poses are world -> device (`X_dev = R X_w + t`), as everywhere in [`crate::gpnp`].

use crate::camera::raymap::{closest_pixel, seed_pixel, PixelRect, RayMap};
use crate::camera::Rays;
use crate::error::{Error, Result};
use crate::limits::{check_at_most, MAX_CURVE_SAMPLES};
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector2, Vector3};

type V3 = Vector3<f64>;

/// Rays whose largest pairwise angle is below this (radians) are flagged as near-parallel: the point along
/// them is poorly determined.
pub const NEAR_PARALLEL_RAD: f64 = 1e-3;
/// Rays whose largest pairwise angle is below this (radians) are parallel: no point is determined.
pub const PARALLEL_RAD: f64 = 1e-12;

/// A triangulated point.
#[derive(Debug, Clone, PartialEq)]
pub struct Triangulated {
    /// The point minimizing the sum of squared distances to the rays' lines (world frame).
    pub point: V3,
    /// Its distance from each ray's line, in the order of the rays.
    pub residuals: Vec<f64>,
    /// The largest angle between two of the rays (radians).
    pub max_angle_rad: f64,
    /// Whether the rays are nearly parallel (`max_angle_rad` < [`NEAR_PARALLEL_RAD`]).
    pub near_parallel: bool,
    /// Whether the point lies in front of (not behind) every ray's origin.
    pub in_front: bool,
}

/// A device-frame ray `(origin, direction)` in the world frame, for a pose world -> device.
pub fn ray_to_world(pose: &Pose, origin: &V3, direction: &V3) -> (V3, V3) {
    let rt = pose.rotation.transpose();
    (rt * (origin - pose.translation), rt * direction)
}

/// The least-squares point of lines `(origin, direction)`: the minimizer of the sum of squared distances, from
/// the normal equations `sum (I - d d^T) X = sum (I - d d^T) c` (for two rays, the midpoint of their common
/// perpendicular).
///
/// Errors: fewer than two rays, non-finite values, a zero direction (InvalidInput); all rays parallel
/// (Degenerate).
pub fn triangulate_many(rays: &[(V3, V3)]) -> Result<Triangulated> {
    if rays.len() < 2 {
        return Err(Error::InvalidInput(format!(
            "triangulation needs at least 2 rays, got {}",
            rays.len()
        )));
    }
    let mut dirs = Vec::with_capacity(rays.len());
    for (i, (c, d)) in rays.iter().enumerate() {
        if !c.iter().chain(d.iter()).all(|x| x.is_finite()) {
            return Err(Error::InvalidInput(format!(
                "ray {i} is not finite (NaN or inf)"
            )));
        }
        let n = d.norm();
        if n < 1e-300 {
            return Err(Error::InvalidInput(format!("ray {i} has a zero direction")));
        }
        dirs.push(d / n);
    }
    let mut max_angle: f64 = 0.0;
    for i in 0..dirs.len() {
        for j in i + 1..dirs.len() {
            let angle = dirs[i].cross(&dirs[j]).norm().atan2(dirs[i].dot(&dirs[j]));
            // Lines, not half-lines: antiparallel rays are parallel lines too.
            max_angle = max_angle.max(angle.min(std::f64::consts::PI - angle));
        }
    }
    if max_angle < PARALLEL_RAD {
        return Err(Error::Degenerate(format!(
            "all {} rays are parallel (largest angle {max_angle:.3e} rad): the point along them is undetermined",
            rays.len()
        )));
    }
    let mut a = Matrix3::zeros();
    let mut b = V3::zeros();
    for ((c, _), d) in rays.iter().zip(&dirs) {
        let proj = Matrix3::identity() - d * d.transpose();
        a += proj;
        b += proj * c;
    }
    let point = a.lu().solve(&b).ok_or_else(|| {
        Error::Degenerate("the rays do not determine a point (singular normal equations)".into())
    })?;
    let mut residuals = Vec::with_capacity(rays.len());
    let mut in_front = true;
    for ((c, _), d) in rays.iter().zip(&dirs) {
        let w = point - c;
        let s = w.dot(d);
        in_front &= s >= 0.0;
        residuals.push((w - d * s).norm());
    }
    Ok(Triangulated {
        point,
        residuals,
        max_angle_rad: max_angle,
        near_parallel: max_angle < NEAR_PARALLEL_RAD,
        in_front,
    })
}

/// The points seen along corresponding rays of two posed devices (ray `i` of `rays_a` with ray `i` of
/// `rays_b`; poses world -> device), each the least-squares point of its two rays in the world frame.
///
/// Errors: different numbers of rays (InvalidInput); a pair of parallel rays (Degenerate, naming the pair).
pub fn triangulate(
    rays_a: &Rays,
    pose_a: &Pose,
    rays_b: &Rays,
    pose_b: &Pose,
) -> Result<Vec<Triangulated>> {
    if rays_a.len() != rays_b.len() {
        return Err(Error::InvalidInput(format!(
            "rays_a has {} rays but rays_b has {}; give one ray of each device per point",
            rays_a.len(),
            rays_b.len()
        )));
    }
    (0..rays_a.len())
        .map(|i| {
            let a = ray_to_world(pose_a, &rays_a.origins[i], &rays_a.directions[i]);
            let b = ray_to_world(pose_b, &rays_b.origins[i], &rays_b.directions[i]);
            triangulate_many(&[a, b]).map_err(|e| match e {
                Error::Degenerate(m) => Error::Degenerate(format!("pair {i}: {m}")),
                Error::InvalidInput(m) => Error::InvalidInput(format!("pair {i}: {m}")),
                other => other,
            })
        })
        .collect()
}

/// How [`matching_curve`] samples the ray of device A.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchingCurveOptions {
    /// Nearest depth along the ray (world units from its origin), > 0.
    pub depth_min: f64,
    /// Farthest depth, > `depth_min`.
    pub depth_max: f64,
    /// Number of depths, spaced evenly in inverse depth (where the curve moves fastest), >= 2.
    pub samples: usize,
    /// A sample is kept when device B has a ray passing within this distance of it (device B's units).
    pub tolerance: f64,
}

impl Default for MatchingCurveOptions {
    fn default() -> Self {
        Self {
            depth_min: 1.0,
            depth_max: 1000.0,
            samples: 200,
            tolerance: 1e-6,
        }
    }
}

/// The matching curve of a world ray in device B: the pixels of B whose rays meet the ray, as a polyline.
/// Points along the ray at the sampled depths are moved into B's frame by `pose_b` (world -> device) and
/// projected into B by finding the pixel whose ray passes closest ([`closest_pixel`], each sample started from
/// the previous one's pixel); samples B does not see within `tolerance` are dropped, so a polyline vertex is a
/// pixel of B that truly sees a point of the ray. Nearest depth first.
pub fn matching_curve(
    ray_world: (V3, V3),
    device_b: &RayMap,
    pose_b: &Pose,
    options: &MatchingCurveOptions,
) -> Result<Vec<Vector2<f64>>> {
    let seeds = device_b.mark_pixels();
    matching_curve_with(
        ray_world,
        |p| device_b.ray(p),
        &device_b.domain(),
        &seeds,
        pose_b,
        options,
    )
}

/// [`matching_curve`] for any device B given as a ray function on a pixel domain, with the candidate pixels
/// that start the first projection (e.g. a coarse grid).
pub fn matching_curve_with<F>(
    ray_world: (V3, V3),
    ray_of_b: F,
    domain_b: &PixelRect,
    seeds: &[Vector2<f64>],
    pose_b: &Pose,
    options: &MatchingCurveOptions,
) -> Result<Vec<Vector2<f64>>>
where
    F: Fn(&Vector2<f64>) -> Option<(V3, V3)>,
{
    let (o, d) = ray_world;
    if !o.iter().chain(d.iter()).all(|x| x.is_finite()) || d.norm() < 1e-300 {
        return Err(Error::InvalidInput(
            "ray_world must have a finite origin and a finite non-zero direction".into(),
        ));
    }
    let o_ = options;
    if !(o_.depth_min > 0.0 && o_.depth_max > o_.depth_min && o_.depth_max.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "matching curve depths must satisfy 0 < depth_min < depth_max < inf, got {} and {}",
            o_.depth_min, o_.depth_max
        )));
    }
    if o_.samples < 2 {
        return Err(Error::InvalidInput(format!(
            "matching curve needs at least 2 samples, got {}",
            o_.samples
        )));
    }
    check_at_most("samples", o_.samples, MAX_CURVE_SAMPLES, "<= 10000")?;
    if !(o_.tolerance >= 0.0 && o_.tolerance.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "matching curve tolerance must be finite and >= 0, got {}",
            o_.tolerance
        )));
    }
    let d = d.normalize();
    let (inv_near, inv_far) = (1.0 / o_.depth_min, 1.0 / o_.depth_max);
    let mut curve = Vec::new();
    let mut previous: Option<Vector2<f64>> = None;
    for k in 0..o_.samples {
        let inv = inv_near + (inv_far - inv_near) * k as f64 / (o_.samples - 1) as f64;
        let x = pose_b.transform(&(o + d * (1.0 / inv)));
        let seed = match previous {
            Some(p) => Some(p),
            None => seed_pixel(&ray_of_b, &x, seeds),
        };
        let mut found = seed.and_then(|s| closest_pixel(&ray_of_b, &x, domain_b, s));
        if previous.is_some() && found.is_none_or(|(_, dist)| dist > o_.tolerance) {
            // The continuation lost the curve (a gap or a fold): start again from the seeds.
            found = seed_pixel(&ray_of_b, &x, seeds)
                .and_then(|s| closest_pixel(&ray_of_b, &x, domain_b, s));
        }
        match found {
            Some((px, dist)) if dist <= o_.tolerance => {
                curve.push(px);
                previous = Some(px);
            }
            _ => previous = None,
        }
    }
    Ok(curve)
}

/// The distance (px) of a pixel from a polyline of pixels (from its only vertex when it has one; infinite when
/// it is empty).
pub fn distance_to_matching_curve(pixel: &Vector2<f64>, curve: &[Vector2<f64>]) -> f64 {
    match curve {
        [] => f64::INFINITY,
        [only] => (pixel - only).norm(),
        _ => curve
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0], w[1]);
                let ab = b - a;
                let len2 = ab.norm_squared();
                let t = if len2 > 0.0 {
                    ((pixel - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (pixel - (a + ab * t)).norm()
            })
            .fold(f64::INFINITY, f64::min),
    }
}
