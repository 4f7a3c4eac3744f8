//! The SSE2 kernel of the pinhole loops: one point a step, its two rows in the lanes of a pair.

use super::{pinhole_projection, PinholeSums, BEHIND_CAMERA_PENALTY};
use crate::camera::Pinhole;
use crate::pose::Pose;
use nalgebra::{Vector2, Vector3};
use wide::f64x2;

/// The cost, sums and completeness of [`super::linearize_pinhole`], one point a step.
pub(super) fn pinhole_sums(
    pose: &Pose,
    xs: &[Vector3<f64>],
    pixels: &[Vector2<f64>],
    camera: &Pinhole,
) -> (f64, PinholeSums, bool) {
    let (mut cost, mut sums, mut complete) = (0.0, PinholeSums::default(), true);
    let f = f64x2::new([camera.fx, camera.fy]);
    for (x, px) in xs.iter().zip(pixels) {
        let Some(p) = pinhole_projection(pose, x, px, camera) else {
            cost += BEHIND_CAMERA_PENALTY;
            complete = false;
            continue;
        };
        cost += 0.5 * (p.e0 * p.e0 + p.e1 * p.e1);
        let (nx, ny, nxy) = (p.nx, p.ny, p.nx * p.ny);
        let n = f64x2::new([nx, ny]);
        let iz = f64x2::splat(p.iz);
        sums.add(&[
            f * f64x2::new([-nxy, -(1.0 + ny * ny)]),
            f * f64x2::new([1.0 + nx * nx, nxy]),
            f * f64x2::new([-ny, nx]),
            f * iz,
            -(f * n) * iz,
            f64x2::new([p.e0, p.e1]),
        ]);
    }
    (cost, sums, complete)
}
