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

/// `d` at unit length; `None` for a zero or non-finite one (a NaN or infinite component). A direction whose squared
/// norm would overflow or underflow (1e200 or 1e-200 in every component) is scaled by its largest component first.
pub fn unit_direction(d: &Vector3<f64>) -> Option<Vector3<f64>> {
    let n2 = d.norm_squared();
    if n2 > f64::MIN_POSITIVE && n2 < f64::MAX {
        // every component finite, and the squares neither overflow nor underflow
        return Some(d * (1.0 / n2.sqrt()));
    }
    if !d.iter().all(|v| v.is_finite()) {
        return None;
    }
    let largest = d.amax();
    if largest == 0.0 {
        return None;
    }
    let scaled = d / largest;
    Some(scaled / scaled.norm())
}

#[cfg(test)]
mod tests {
    use super::unit_direction;
    use nalgebra::Vector3;

    #[test]
    fn unit_direction_refuses_zero_and_non_finite_and_keeps_extreme_scales() {
        assert!(unit_direction(&Vector3::new(0.0, 0.0, 0.0)).is_none());
        assert!(unit_direction(&Vector3::new(1.0, f64::NAN, 0.0)).is_none());
        assert!(unit_direction(&Vector3::new(f64::INFINITY, 1.0, 0.0)).is_none());
        for scale in [1e-200, 1.0, 1e200] {
            let u = unit_direction(&(Vector3::new(3.0, -4.0, 12.0) * scale)).unwrap();
            assert!(
                (u - Vector3::new(3.0, -4.0, 12.0) / 13.0).norm() < 1e-15,
                "{scale}: {u}"
            );
        }
    }
}
