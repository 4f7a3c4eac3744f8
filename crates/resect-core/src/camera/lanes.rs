//! Points in SIMD lanes for the batched unprojection ([`super::UnprojectAll`]): one formula written once for a
//! scalar and for lanes ([`Lanes`]), points loaded into lanes and bearings taken out of them, and the step budget
//! and tolerance of the batched Newton iterations of the distortion models.
//!
//! The distortion models iterate on eight points at once ([`f64x8`]): the iterations of the lanes are independent,
//! so that on SSE2 every operation is four independent two-lane ones that overlap (with four lanes the steps wait
//! on their divisions).

use nalgebra::{Vector2, Vector3};
use std::ops::{Add, Div, Mul, Sub};
use wide::{f64x4, f64x8};

/// Newton steps the batched inversions take at most before a point goes to its model's per-point solver.
/// From one fixed-point step as the start, four suffice over the image of a usual calibration; close to the turning
/// point of a strong distortion (k1 = -0.3) up to seven.
pub const NEWTON_STEPS: usize = 8;

/// Relative residual (to `max(1, |distorted|)`, in normalized coordinates) at which a batched Newton iteration
/// has converged: a few roundings of the distortion's evaluation, 2e-11 px at a focal length of 10,000 px.
pub const NEWTON_TOLERANCE: f64 = 2e-15;

/// The arithmetic a distortion formula needs, so that it is written once for `f64` and for [`f64x8`].
pub trait Lanes:
    Copy
    + From<f64>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Add<f64, Output = Self>
    + Mul<f64, Output = Self>
{
}

impl Lanes for f64 {}
impl Lanes for f64x8 {}

/// The coordinates of up to four points in lanes (x, y); a short chunk repeats its last point.
pub fn load4(chunk: &[Vector2<f64>]) -> (f64x4, f64x4) {
    let at = |k: usize| chunk[k.min(chunk.len() - 1)];
    let (a, b, c, d) = (at(0), at(1), at(2), at(3));
    (
        f64x4::new([a.x, b.x, c.x, d.x]),
        f64x4::new([a.y, b.y, c.y, d.y]),
    )
}

/// The coordinates of up to eight points in lanes (x, y); a short chunk repeats its last point.
pub fn load8(chunk: &[Vector2<f64>]) -> (f64x8, f64x8) {
    let at = |k: usize| chunk[k.min(chunk.len() - 1)];
    (
        f64x8::new(std::array::from_fn(|k| at(k).x)),
        f64x8::new(std::array::from_fn(|k| at(k).y)),
    )
}

/// Appends the first `len` lanes of the bearings `(x, y, z)` of a chunk of points whose first is point `at`, and
/// the indices of the lanes not set in the mask `settled` to `unsettled`.
pub fn push(
    (x, y, z): (f64x8, f64x8, f64x8),
    settled: f64x8,
    (at, len): (usize, usize),
    bearings: &mut Vec<Vector3<f64>>,
    unsettled: &mut Vec<usize>,
) {
    let (x, y, z) = (x.to_array(), y.to_array(), z.to_array());
    bearings.extend((0..len).map(|k| Vector3::new(x[k], y[k], z[k])));
    let mask = settled.to_bitmask();
    if mask & ((1 << len) - 1) != (1 << len) - 1 {
        unsettled.extend((0..len).filter(|k| mask & (1 << k) == 0).map(|k| at + k));
    }
}
