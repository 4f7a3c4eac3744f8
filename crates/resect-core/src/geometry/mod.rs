//! Shared maths below every solver: the normalization frame, the shape of a point cloud, small symmetric
//! eigenproblems, tangent frames, the angular cost of a pose against bearings, polynomial roots (derivative
//! isolation, and Sturm sequences for octics), the intersection of three quadrics, absolute orientation, the
//! Jacobians of SO(3), the small positive-definite systems of the refinement and the block-tridiagonal systems of a
//! sequence.

pub mod angular;
pub mod block_tridiagonal;
pub mod eigen;
pub mod frame;
pub mod plane_incidence;
pub mod poly;
pub mod quartic;
pub mod rigid;
pub mod shape;
pub mod so3;
pub mod spd;
pub mod sturm;
pub mod tangent;
pub mod three_quadrics;
pub mod upright;
pub mod vertical_turn;

use nalgebra::Vector3;

/// `d` at unit length, scaled by its largest component first so that no finite non-zero direction overflows or
/// underflows on the way (1e200 or 1e-200 in every component); `None` for a zero or non-finite one.
pub fn unit_direction(d: &Vector3<f64>) -> Option<Vector3<f64>> {
    // `max` passes over a NaN: a direction with one is caught by the finiteness of every component
    let largest = d.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if !(largest.is_finite() && largest > 0.0 && d.iter().all(|v| v.is_finite())) {
        return None;
    }
    let scaled = d / largest;
    Some(scaled / scaled.norm())
}
