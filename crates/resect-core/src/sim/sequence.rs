//! Seeded sequences of a camera moving about a planar or 3D target (a square marker, a board of markers, a
//! crane's control points): smooth motion (every quantity a sum of slow sinusoids with random phases) or jerky
//! motion (the same with a hand shake: low-pass filtered noise of a few frames' correlation), imaged through the
//! crane paper's virtual camera (f = 800 px, 640 x 480) with Gaussian pixel noise. Points outside the image are
//! not observed.

use super::{WANG_ZHAO_FOCAL_PX, WANG_ZHAO_HEIGHT, WANG_ZHAO_WIDTH};
use crate::camera::{CameraModel, Pinhole};
use crate::pose::{matrix_from_rvec, Pose};
use crate::rng::Rng;
use nalgebra::{Matrix3, Vector2, Vector3};

/// How the camera moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Slow sinusoids.
    Smooth,
    /// Slow sinusoids and a hand shake.
    Jerky,
}

/// One frame of a sequence.
#[derive(Debug, Clone)]
pub struct SequenceFrame {
    /// The true pose world -> camera.
    pub pose_true: Pose,
    /// The target points inside the image.
    pub visible: Vec<usize>,
    /// Their observed pixels (with noise).
    pub pixels: Vec<Vector2<f64>>,
}

/// The parameters of a sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceSpec {
    /// Frames.
    pub frames: usize,
    /// The motion.
    pub motion: Motion,
    /// Pixel noise per coordinate.
    pub noise_px: f64,
    /// The nearest and farthest camera distance, in target sizes (the largest distance between two target
    /// points).
    pub distance: (f64, f64),
    /// The largest tilt of the viewing direction from the target's normal (degrees; the smallest is 0).
    pub max_tilt_deg: f64,
    /// The seed.
    pub seed: u64,
}

/// The camera of the sequences.
pub fn sequence_camera() -> Pinhole {
    Pinhole::new(
        WANG_ZHAO_FOCAL_PX,
        WANG_ZHAO_FOCAL_PX,
        (WANG_ZHAO_WIDTH as f64 - 1.0) / 2.0,
        (WANG_ZHAO_HEIGHT as f64 - 1.0) / 2.0,
    )
}

/// A slow sinusoid in [-1, 1] of period `period` frames with a random phase.
struct Wave {
    period: f64,
    phase: f64,
}

impl Wave {
    fn new(rng: &mut Rng, period: f64) -> Self {
        Self {
            period: period * rng.uniform_in(0.8, 1.25),
            phase: rng.uniform_in(0.0, std::f64::consts::TAU),
        }
    }

    fn at(&self, t: f64) -> f64 {
        (std::f64::consts::TAU * t / self.period + self.phase).sin()
    }
}

/// Low-pass filtered Gaussian noise of unit standard deviation and a correlation of a few frames.
fn shake(rng: &mut Rng, n: usize) -> Vec<f64> {
    let a: f64 = 0.7;
    let gain = (1.0 - a * a).sqrt();
    let mut x = 0.0;
    let mut first = 0.0;
    (0..n)
        .map(|_| {
            x = a * x + gain * rng.normal();
            first = a * first + gain * x;
            first
        })
        .collect()
}

/// The rotation world -> camera of a camera looking at the target from the direction `tilt` from its normal
/// (+z) towards the azimuth `azimuth`, rolled by `roll` about its axis: the straight-down view `diag(1, -1, -1)`
/// tilted about the horizontal axis across the azimuth, smooth over the whole hemisphere (a look-at with a fixed
/// up vector twists fast near that vector).
fn viewing(tilt: f64, azimuth: f64, roll: f64) -> Matrix3<f64> {
    let axis = Vector3::new(-azimuth.sin(), azimuth.cos(), 0.0);
    let camera_to_world =
        matrix_from_rvec(&(axis * tilt)) * Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    matrix_from_rvec(&Vector3::new(0.0, 0.0, roll)) * camera_to_world.transpose()
}

/// A sequence about `target` (points in its own frame; a planar target in its z = 0 plane, seen from +z).
pub fn target_sequence(target: &[Vector3<f64>], spec: &SequenceSpec) -> Vec<SequenceFrame> {
    let mut rng = Rng::new(spec.seed);
    let centroid = target.iter().sum::<Vector3<f64>>() / target.len().max(1) as f64;
    let size = target
        .iter()
        .flat_map(|a| target.iter().map(move |b| (a - b).norm()))
        .fold(0.0_f64, f64::max);
    let (near, far) = spec.distance;
    let waves: Vec<Wave> = [400.0, 240.0, 600.0, 300.0, 350.0, 450.0]
        .iter()
        .map(|&p| Wave::new(&mut rng, p))
        .collect();
    let azimuth0 = rng.uniform_in(0.0, std::f64::consts::TAU);
    let jerky = spec.motion == Motion::Jerky;
    let shakes: Vec<Vec<f64>> = (0..4)
        .map(|_| match jerky {
            true => shake(&mut rng, spec.frames),
            false => vec![0.0; spec.frames],
        })
        .collect();
    let camera = sequence_camera();
    let max_tilt = spec.max_tilt_deg.to_radians();
    (0..spec.frames)
        .map(|k| {
            let t = k as f64;
            let distance = size
                * (0.5 * (near + far) + 0.5 * (far - near) * waves[0].at(t))
                * (1.0 + 0.03 * shakes[0][k]);
            let tilt = (0.5 * max_tilt * (1.0 + waves[1].at(t)) + 0.03 * shakes[1][k]).abs();
            let azimuth = azimuth0 + std::f64::consts::TAU * t / 600.0 + 0.3 * waves[2].at(t);
            let roll = 0.35 * waves[3].at(t) + 0.05 * shakes[2][k];
            let look = viewing(tilt, azimuth, roll);
            // the camera's axis, -normal, points at the centroid
            let normal = -look.row(2).transpose();
            let centre = centroid + normal * distance;
            // the target off the image centre by up to about 8 deg
            let aim = Vector3::new(0.14 * waves[4].at(t), 0.1 * waves[5].at(t), 0.0)
                + Vector3::new(0.0, 0.02 * shakes[3][k], 0.0);
            let rotation = matrix_from_rvec(&aim) * look;
            let pose_true = Pose::new(rotation, -rotation * centre);
            let (mut visible, mut pixels) = (Vec::new(), Vec::new());
            for (i, p) in target.iter().enumerate() {
                let Some(px) = camera.project(&pose_true.transform(p)) else {
                    continue;
                };
                let inside = px.x >= 0.0
                    && px.y >= 0.0
                    && px.x <= WANG_ZHAO_WIDTH as f64 - 1.0
                    && px.y <= WANG_ZHAO_HEIGHT as f64 - 1.0;
                if inside {
                    visible.push(i);
                    pixels.push(px + Vector2::new(rng.normal(), rng.normal()) * spec.noise_px);
                }
            }
            SequenceFrame {
                pose_true,
                visible,
                pixels,
            }
        })
        .collect()
}

/// The corners of a square marker of side `size` centred in its z = 0 plane (OpenCV's order: top-left,
/// top-right, bottom-right, bottom-left).
pub fn square_marker(size: f64) -> Vec<Vector3<f64>> {
    let h = size / 2.0;
    vec![
        Vector3::new(-h, h, 0.0),
        Vector3::new(h, h, 0.0),
        Vector3::new(h, -h, 0.0),
        Vector3::new(-h, -h, 0.0),
    ]
}
