//! Seeded scene generators following the simulation protocols of both papers, so that Rust tests, Python tests
//! and the benchmarks all draw the same problems.
//!
//! - [`wang_zhao_scene`]: Wang & Zhao 2019, "An accurate and stable pose estimation method based on geometry for
//!   port hoisting machinery", IEEE Access 7, Section V.A.
//! - [`chen_chang_scene`]: Chen & Chang 2004, "On pose recovery for generalized visual sensors", IEEE TPAMI 26(7),
//!   Section 5.
//! - [`sequence`]: a camera moving about a target, frame after frame.

pub mod sequence;

use crate::camera::{CameraModel, Pinhole, Rays};
use crate::error::{Error, Result};
use crate::limits::{check_at_most, MAX_SCENE_POINTS};
use crate::pose::{matrix_from_euler_yxz, photo_from_cv, Pose};
use crate::rng::Rng;
use nalgebra::{Matrix3, Vector2, Vector3};

/// Focal length of the crane paper's virtual camera (px).
pub const WANG_ZHAO_FOCAL_PX: f64 = 800.0;
/// Image width of the crane paper's virtual camera (px).
pub const WANG_ZHAO_WIDTH: u32 = 640;
/// Image height of the crane paper's virtual camera (px).
pub const WANG_ZHAO_HEIGHT: u32 = 480;
/// Fraction of the half image kept free at the border when the camera is placed.
const IMAGE_MARGIN: f64 = 0.05;
/// Largest angle (deg) between the viewing direction and the plane normal for a random coplanar scene.
const MAX_COPLANAR_TILT_DEG: f64 = 80.0;

/// A central-camera scene: world points, their pixels (noisy and exact), the camera and the true pose.
#[derive(Debug, Clone)]
pub struct CentralScene {
    /// Control points (world frame).
    pub object_points: Vec<Vector3<f64>>,
    /// Observed pixels, with noise.
    pub pixels: Vec<Vector2<f64>>,
    /// Exact pixels.
    pub pixels_true: Vec<Vector2<f64>>,
    /// The camera that imaged them.
    pub camera: Pinhole,
    /// Image size (width, height).
    pub image_size: (u32, u32),
    /// The true pose world -> camera.
    pub pose_true: Pose,
}

impl CentralScene {
    /// Unit bearings of the observed pixels.
    pub fn bearings(&self) -> Vec<Vector3<f64>> {
        self.pixels
            .iter()
            .map(|p| {
                self.camera
                    .unproject(p)
                    .expect("pinhole unprojection of a finite pixel")
            })
            .collect()
    }
}

/// A generalized scene: world points, the rays that observe them (noisy and exact) and the true pose.
#[derive(Debug, Clone)]
pub struct GeneralizedScene {
    /// World points.
    pub object_points: Vec<Vector3<f64>>,
    /// Observed rays (directions perturbed).
    pub rays: Rays,
    /// Exact rays.
    pub rays_true: Rays,
    /// The true pose world -> device.
    pub pose_true: Pose,
}

/// The crane paper's simulation (Section V.A): f = 800 px, 640 x 480 px, `n` control points uniform in
/// \[-2, 2\] x \[-2, 2\] x \[0, 4\] (or z = 0 when `coplanar`), Gaussian pixel noise of `noise_px` per coordinate.
///
/// Attitude: with `attitude_deg = None` a random attitude; uniform on SO(3) for non-coplanar points, and for
/// coplanar points uniform among those whose viewing direction is within 80 deg of the plane normal (the camera
/// on the +z side). With `Some(a)` (the paper's Fig. 10 experiment), the photogrammetric attitude is
/// alpha = a, beta = 0, gamma uniform in [-180, 180) deg: the viewing direction is tilted by `a` from looking
/// straight down the -z axis onto the points.
///
/// Placement rule: the camera looks at the centroid of the points from the distance `d = s d_min`, where `d_min`
/// is the smallest distance at which every point is in front of the camera (depth >= 10% of d_min) and inside the
/// image with a 5% margin, and `s` is uniform in [1, 1.5].
pub fn wang_zhao_scene(
    n: usize,
    noise_px: f64,
    coplanar: bool,
    attitude_deg: Option<f64>,
    seed: u64,
) -> Result<CentralScene> {
    if n < 3 {
        return Err(Error::InvalidInput(format!(
            "wang_zhao_scene needs n >= 3 points, got {n}"
        )));
    }
    check_at_most("n", n, MAX_SCENE_POINTS, "<= 1000000")?;
    if !(noise_px.is_finite() && noise_px >= 0.0) {
        return Err(Error::OutOfRange {
            parameter: "noise_px",
            value: noise_px,
            requirement: "finite and >= 0",
        });
    }
    if let Some(a) = attitude_deg {
        if !(a.is_finite() && a.abs() < 90.0) {
            return Err(Error::OutOfRange {
                parameter: "attitude_deg",
                value: a,
                requirement: "in (-90, 90)",
            });
        }
    }
    let mut rng = Rng::new(seed);
    let object_points: Vec<Vector3<f64>> = (0..n)
        .map(|_| {
            let z = if coplanar {
                0.0
            } else {
                rng.uniform_in(0.0, 4.0)
            };
            Vector3::new(rng.uniform_in(-2.0, 2.0), rng.uniform_in(-2.0, 2.0), z)
        })
        .collect();
    let rotation = scene_rotation(&mut rng, coplanar, attitude_deg);
    let centroid = object_points.iter().sum::<Vector3<f64>>() / n as f64;
    let f = WANG_ZHAO_FOCAL_PX;
    let (w, h) = (WANG_ZHAO_WIDTH as f64, WANG_ZHAO_HEIGHT as f64);
    let distance =
        closest_distance(&object_points, &rotation, &centroid) * rng.uniform_in(1.0, 1.5);
    let translation = Vector3::new(0.0, 0.0, distance) - rotation * centroid;
    let pose_true = Pose::new(rotation, translation);
    let camera = Pinhole::new(f, f, 0.5 * (w - 1.0), 0.5 * (h - 1.0));
    let pixels_true: Vec<Vector2<f64>> = object_points
        .iter()
        .map(|p| {
            camera
                .project(&pose_true.transform(p))
                .expect("placement keeps every point in front")
        })
        .collect();
    let pixels = pixels_true
        .iter()
        .map(|p| p + Vector2::new(rng.normal(), rng.normal()) * noise_px)
        .collect();
    Ok(CentralScene {
        object_points,
        pixels,
        pixels_true,
        camera,
        image_size: (WANG_ZHAO_WIDTH, WANG_ZHAO_HEIGHT),
        pose_true,
    })
}

/// The camera's attitude in a Wang-Zhao scene: the given pitch with a random roll (`attitude_deg`), else random,
/// looking down onto a coplanar target within [`MAX_COPLANAR_TILT_DEG`].
fn scene_rotation(rng: &mut Rng, coplanar: bool, attitude_deg: Option<f64>) -> Matrix3<f64> {
    match attitude_deg {
        Some(a) => {
            let gamma = rng.uniform_in(-180.0, 180.0);
            photo_from_cv(&matrix_from_euler_yxz([
                a.to_radians(),
                0.0,
                gamma.to_radians(),
            ]))
        }
        None if coplanar => loop {
            let r = rng.rotation();
            // The viewing direction (camera +z) in the world is the third row of R; it must point down onto
            // the plane (towards -z) within the tilt bound.
            if -r[(2, 2)] >= MAX_COPLANAR_TILT_DEG.to_radians().cos() {
                break r;
            }
        },
        None => rng.rotation(),
    }
}

/// The smallest distance along the viewing axis at which a camera of attitude `rotation` aimed at `centroid` sees
/// every point inside the Wang-Zhao image (with its margin) and at a depth of at least a tenth of the distance.
fn closest_distance(
    points: &[Vector3<f64>],
    rotation: &Matrix3<f64>,
    centroid: &Vector3<f64>,
) -> f64 {
    let f = WANG_ZHAO_FOCAL_PX;
    let half_w = 0.5 * WANG_ZHAO_WIDTH as f64 * (1.0 - IMAGE_MARGIN);
    let half_h = 0.5 * WANG_ZHAO_HEIGHT as f64 * (1.0 - IMAGE_MARGIN);
    // Point i in a camera at distance d along the viewing axis: q_i + (0, 0, d), q_i = R (p_i - centroid); it is
    // inside the image when f |q_x| / (q_z + d) <= half width (same for y) and deep enough when q_z + d >= 0.1 d.
    points
        .iter()
        .map(|p| {
            let q = rotation * (p - centroid);
            (f * q.x.abs() / half_w - q.z)
                .max(f * q.y.abs() / half_h - q.z)
                .max(-q.z / 0.9)
        })
        .fold(1e-3_f64, f64::max)
}

/// Radius of the disk holding the ray origins in Chen & Chang's simulation.
pub const CHEN_CHANG_DISK_RADIUS: f64 = 10.0;
/// Half side of the cube the random translations are drawn from.
const CHEN_CHANG_TRANSLATION_RANGE: f64 = 100.0;

/// Chen & Chang's simulation (Section 5): `n_rays` rays whose origins are uniform in a disk of radius 10 (the
/// device's z = 0 plane) and whose directions are uniform on the sphere; one point on each ray at a distance
/// uniform in `depth` from its origin; a rigid transform whose three Euler angles (y-x-z, eq. 7 of the crane
/// paper) are uniform in [0, w_deg] and whose translation is uniform in [-100, 100]^3. Direction noise: each
/// observed direction is tilted by an angle uniform in [0, s_deg] about a uniformly random perpendicular axis
/// (the paper's "stereo angle" range [0, S]).
pub fn chen_chang_scene(
    n_rays: usize,
    w_deg: f64,
    s_deg: f64,
    depth: (f64, f64),
    seed: u64,
) -> Result<GeneralizedScene> {
    if n_rays < 3 {
        return Err(Error::InvalidInput(format!(
            "chen_chang_scene needs n_rays >= 3, got {n_rays}"
        )));
    }
    check_at_most("n_rays", n_rays, MAX_SCENE_POINTS, "<= 1000000")?;
    if !(w_deg.is_finite() && s_deg.is_finite() && s_deg >= 0.0) {
        return Err(Error::InvalidInput(format!(
            "w_deg and s_deg must be finite, s_deg >= 0; got {w_deg}, {s_deg}"
        )));
    }
    if !(depth.0.is_finite() && depth.1.is_finite() && 0.0 < depth.0 && depth.0 <= depth.1) {
        return Err(Error::InvalidInput(format!(
            "depth must satisfy 0 < min <= max, got {depth:?}"
        )));
    }
    let mut rng = Rng::new(seed);
    let mut origins = Vec::with_capacity(n_rays);
    let mut directions = Vec::with_capacity(n_rays);
    let mut device_points = Vec::with_capacity(n_rays);
    for _ in 0..n_rays {
        let radius = CHEN_CHANG_DISK_RADIUS * rng.uniform().sqrt();
        let phi = rng.uniform_in(0.0, std::f64::consts::TAU);
        let c = Vector3::new(radius * phi.cos(), radius * phi.sin(), 0.0);
        let v = rng.unit_vector();
        device_points.push(c + v * rng.uniform_in(depth.0, depth.1));
        origins.push(c);
        directions.push(v);
    }
    let angles = [0, 1, 2].map(|_| rng.uniform_in(0.0, w_deg).to_radians());
    let rotation = matrix_from_euler_yxz(angles);
    let r = CHEN_CHANG_TRANSLATION_RANGE;
    let translation = Vector3::new(
        rng.uniform_in(-r, r),
        rng.uniform_in(-r, r),
        rng.uniform_in(-r, r),
    );
    let pose_true = Pose::new(rotation, translation);
    let inverse = pose_true.inverse();
    let object_points = device_points.iter().map(|p| inverse.transform(p)).collect();
    let noisy: Vec<Vector3<f64>> = directions
        .iter()
        .map(|v| {
            let angle = rng.uniform_in(0.0, s_deg).to_radians();
            let axis = v.cross(&rng.unit_vector()).normalize();
            let rot = crate::pose::matrix_from_rvec(&(axis * angle));
            rot * v
        })
        .collect();
    Ok(GeneralizedScene {
        object_points,
        rays: Rays::new(origins.clone(), noisy)?,
        rays_true: Rays::new(origins, directions)?,
        pose_true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wang_zhao_points_are_inside_and_in_front() {
        for seed in 0..200 {
            for coplanar in [false, true] {
                let s = wang_zhao_scene(10, 0.0, coplanar, None, seed).unwrap();
                for (p, px) in s.object_points.iter().zip(&s.pixels_true) {
                    assert!(s.pose_true.transform(p).z > 0.0);
                    assert!(
                        px.x >= 0.0 && px.x <= 639.0 && px.y >= 0.0 && px.y <= 479.0,
                        "{px}"
                    );
                }
                if coplanar {
                    assert!(s.object_points.iter().all(|p| p.z == 0.0));
                }
            }
        }
    }

    #[test]
    fn wang_zhao_is_deterministic_and_noise_has_the_asked_sigma() {
        let a = wang_zhao_scene(500, 2.0, false, None, 3).unwrap();
        let b = wang_zhao_scene(500, 2.0, false, None, 3).unwrap();
        assert_eq!(a.pixels, b.pixels);
        let var: f64 = a
            .pixels
            .iter()
            .zip(&a.pixels_true)
            .map(|(p, q)| (p - q).norm_squared())
            .sum::<f64>()
            / (2.0 * 500.0);
        assert!((var.sqrt() - 2.0).abs() < 0.15, "sigma {}", var.sqrt());
    }

    #[test]
    fn wang_zhao_attitude_sets_the_tilt() {
        let s = wang_zhao_scene(8, 0.0, false, Some(40.0), 1).unwrap();
        let view = s.pose_true.rotation.row(2).transpose();
        let tilt = view.dot(&Vector3::new(0.0, 0.0, -1.0)).acos().to_degrees();
        assert!((tilt - 40.0).abs() < 1e-9, "tilt {tilt}");
    }

    #[test]
    fn chen_chang_points_lie_on_their_rays() {
        let s = chen_chang_scene(50, 140.0, 0.0, (10.0, 500.0), 9).unwrap();
        for (i, p) in s.object_points.iter().enumerate() {
            let q = s.pose_true.transform(p);
            assert!(s.rays_true.distance(i, &q) < 1e-9);
            assert!(s.rays.distance(i, &q) < 1e-9);
            assert!(s.rays.origins[i].norm() <= CHEN_CHANG_DISK_RADIUS);
        }
    }

    #[test]
    fn chen_chang_noise_stays_in_its_cone() {
        let s = chen_chang_scene(200, 50.0, 2.0, (10.0, 500.0), 4).unwrap();
        let max = (0..200)
            .map(|i| {
                s.rays.directions[i]
                    .dot(&s.rays_true.directions[i])
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees()
            })
            .fold(0.0, f64::max);
        assert!(max <= 2.0 + 1e-9 && max > 1.5, "max deviation {max}");
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert!(wang_zhao_scene(2, 1.0, false, None, 0).is_err());
        assert!(wang_zhao_scene(5, f64::NAN, false, None, 0).is_err());
        assert!(wang_zhao_scene(5, 1.0, false, Some(95.0), 0).is_err());
        assert!(chen_chang_scene(50, 20.0, -1.0, (10.0, 500.0), 0).is_err());
        assert!(chen_chang_scene(50, 20.0, 1.0, (0.0, 500.0), 0).is_err());
    }
}
