//! The inversion of a two-dimensional lens distortion by Newton's method, for the models whose distortion has no
//! closed-form inverse (COLMAP's thin prism fisheye models): from the distorted point itself, full Newton steps
//! halved until the residual decreases, until the residual reaches rounding level. The preimage is accepted only
//! on the branch of the distortion that contains the centre, so that a pixel beyond a fold of the distortion gets
//! no bearing rather than a wrong one.

use super::UnprojectError;
use nalgebra::{Matrix2, Vector2};

/// Maximum number of Newton iterations.
const MAX_ITERATIONS: usize = 50;

/// Points sampled on the segment from the centre to a preimage to check that the Jacobian stays regular there.
const BRANCH_SAMPLES: usize = 16;

/// The point `m` with `distortion(m) = distorted`, where `distortion` gives the distorted point and its 2 x 2
/// Jacobian (or `None` where it is not defined); `NoConvergence` when Newton's method does not reach a residual of
/// 1e-13 (relative to `max(1, |distorted|)`), or reaches it beyond a fold (the Jacobian's determinant is not
/// positive somewhere on the segment from the centre to `m`).
pub fn invert_distortion<F>(
    distortion: F,
    distorted: &Vector2<f64>,
) -> Result<Vector2<f64>, UnprojectError>
where
    F: Fn(&Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>,
{
    invert_distortion_beyond(distortion, distorted, 0.0)
}

/// [`invert_distortion`] with the check of the branch only for a preimage farther than `checked_radius` from the
/// centre: the caller knows the disc of that radius to lie on the central branch ([`central_branch_radius`]).
pub fn invert_distortion_beyond<F>(
    distortion: F,
    distorted: &Vector2<f64>,
    checked_radius: f64,
) -> Result<Vector2<f64>, UnprojectError>
where
    F: Fn(&Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>,
{
    if !distorted.iter().all(|v| v.is_finite()) {
        return Err(UnprojectError::NotFinite);
    }
    let scale = distorted.norm().max(1.0);
    let target = 4.0 * f64::EPSILON * scale;
    let tolerance = 1e-13 * scale;
    let residual_of = |m: &Vector2<f64>| distortion(m).map(|(d, j)| (d - distorted, j));
    let mut m = *distorted;
    let (mut residual, mut jacobian) = residual_of(&m).ok_or(UnprojectError::NoConvergence)?;
    for _ in 0..MAX_ITERATIONS {
        if residual.norm() <= target {
            break;
        }
        let Some(inverse) = regular_inverse(&jacobian) else {
            return Err(UnprojectError::NoConvergence);
        };
        let step = inverse * residual;
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..30 {
            if let Some((r, j)) = residual_of(&(m - step * t)) {
                if r.norm() < residual.norm() {
                    (m, residual, jacobian) = (m - step * t, r, j);
                    accepted = true;
                    break;
                }
            }
            t *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    let on_branch = || m.norm() <= checked_radius || on_central_branch(&distortion, &m);
    if residual.norm() <= tolerance && on_branch() {
        Ok(m)
    } else {
        Err(UnprojectError::NoConvergence)
    }
}

/// The inverse of a 2 x 2 matrix whose determinant is not negligible against its entries.
fn regular_inverse(j: &Matrix2<f64>) -> Option<Matrix2<f64>> {
    let det = j.determinant();
    let scale = j.abs().max().max(f64::MIN_POSITIVE);
    (det.is_finite() && det.abs() > 1e-14 * scale * scale)
        .then(|| Matrix2::new(j.m22, -j.m12, -j.m21, j.m11) / det)
}

/// Rings and points per ring of [`central_branch_radius`].
const RINGS: usize = 32;
const RING_POINTS: usize = 32;

/// The radius up to which the distortion is on its central branch, as [`invert_distortion`] checks it (the
/// Jacobian's determinant and trace positive), checked on `RINGS` rings of `RING_POINTS` points out to
/// `max_radius`, more densely than the per-point check samples a segment: the largest ring radius within which
/// every ring passes (0 when the first fails). Computed once per camera, it spares the per-point check inside.
pub fn central_branch_radius<F>(distortion: F, max_radius: f64) -> f64
where
    F: Fn(&Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>,
{
    let regular = |m: Vector2<f64>| {
        distortion(&m).is_some_and(|(_, j)| j.determinant() > 0.0 && j.trace() > 0.0)
    };
    let directions: Vec<Vector2<f64>> = (0..RING_POINTS)
        .map(|k| {
            let angle = std::f64::consts::TAU * k as f64 / RING_POINTS as f64;
            Vector2::new(angle.cos(), angle.sin())
        })
        .collect();
    let mut radius = 0.0;
    for ring in 1..=RINGS {
        let r = max_radius * ring as f64 / RINGS as f64;
        let passes = directions.iter().all(|d| regular(d * r));
        if !passes {
            break;
        }
        radius = r;
    }
    radius
}

/// Whether the Jacobian's determinant is positive at `m` and at points sampled on the segment from the centre to
/// it: the branch of the distortion through the centre (where it is the identity to first order).
fn on_central_branch<F>(distortion: &F, m: &Vector2<f64>) -> bool
where
    F: Fn(&Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)>,
{
    (1..=BRANCH_SAMPLES).all(|i| {
        let at = m * (i as f64 / BRANCH_SAMPLES as f64);
        distortion(&at).is_some_and(|(_, j)| j.determinant() > 0.0 && j.trace() > 0.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A radial distortion m (1 + k |m|²) with its Jacobian.
    fn radial(k: f64) -> impl Fn(&Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        move |m: &Vector2<f64>| {
            let r2 = m.norm_squared();
            let f = 1.0 + k * r2;
            Some((
                m * f,
                Matrix2::identity() * f + m * m.transpose() * (2.0 * k),
            ))
        }
    }

    #[test]
    fn the_central_branch_radius_stops_before_the_fold() {
        // m (1 - 0.2 |m|²): the determinant (1 - 0.2 r²)(1 - 0.6 r²) is positive up to r = sqrt(5/3) = 1.29
        let radius = central_branch_radius(radial(-0.2), 3.0);
        assert!(
            radius < 1.2910 && radius > 1.2910 - 3.0 / RINGS as f64,
            "{radius}"
        );
        // a mild distortion is regular everywhere out to the bound
        assert_eq!(central_branch_radius(radial(0.01), 3.0), 3.0);
        // inside the radius the preimage is the one of the full check
        let d = radial(-0.2);
        let distorted = d(&Vector2::new(0.5, 0.7)).unwrap().0;
        assert_eq!(
            invert_distortion_beyond(&d, &distorted, radius),
            invert_distortion(&d, &distorted)
        );
    }

    #[test]
    fn inverts_on_the_central_branch_and_refuses_beyond_the_fold() {
        let d = radial(-0.2);
        let m = Vector2::new(0.6, -0.9);
        let distorted = d(&m).unwrap().0;
        let back = invert_distortion(&d, &distorted).unwrap();
        assert!((back - m).norm() < 1e-15);
        // the fold of m (1 - 0.2 |m|²) is at |m|² = 5/3, where the distorted radius is 0.86; beyond it no preimage
        assert_eq!(
            invert_distortion(&d, &Vector2::new(0.9, 0.0)),
            Err(UnprojectError::NoConvergence)
        );
        assert_eq!(
            invert_distortion(&d, &Vector2::new(f64::NAN, 0.0)),
            Err(UnprojectError::NotFinite)
        );
    }
}
