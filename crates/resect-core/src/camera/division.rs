//! The one-parameter division model (A. W. Fitzgibbon, "Simultaneous linear estimation of multiple view geometry
//! and lens distortion", CVPR 2001): with the distorted normalized point `d = ((u - cx)/f, (v - cy)/f)`, the
//! undistorted one is `d / (1 + lambda |d|²)`; unprojection is closed-form, projection a quadratic.

use super::pinhole::{bearing_from_normalized, normalize_with_jacobian, Pinhole};
use super::registry::{wrong_count, ModelSpec, Positive};
use super::{CameraModel, UnprojectError};
use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// A division-model camera: focal length and principal point (px), distortion `lambda`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Division {
    /// Focal length (px).
    pub f: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Division coefficient.
    pub lambda: f64,
}

impl ModelSpec for Division {
    const NAME: &'static str = "division";
    const PARAMS: &'static [&'static str] = &["f", "cx", "cy", "lambda"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[("f", Positive::FocalLength)];
    const EXAMPLE: &'static [f64] = &[500.0, 319.5, 239.5, -0.2];
    // COLMAP has no division model: no `COLMAP` entry.

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[f, cx, cy, lambda] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        Ok(Self { f, cx, cy, lambda })
    }

    fn params(&self) -> Vec<f64> {
        vec![self.f, self.cx, self.cy, self.lambda]
    }
}

impl Division {
    fn pinhole(&self) -> Pinhole {
        Pinhole::new(self.f, self.f, self.cx, self.cy)
    }
}

impl CameraModel for Division {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (n, jn) = normalize_with_jacobian(point)?;
        // |d| = s |n| with s = 2 / (1 + q), q = sqrt(1 - 4 lambda |n|²): the root on the central branch
        let q = (1.0 - 4.0 * self.lambda * n.norm_squared()).sqrt();
        if !q.is_finite() || q <= 0.0 {
            return None;
        }
        let s = 2.0 / (1.0 + q);
        let d = n * s;
        let jd = Matrix2::identity() * s + n * n.transpose() * (8.0 * self.lambda / (q * (1.0 + q).powi(2)));
        let k = self.pinhole();
        Some((k.pixel_from_normalized(&d), k.normalized_jacobian() * jd * jn))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.pinhole().is_valid() || !self.lambda.is_finite() {
            return Err(UnprojectError::NotFinite);
        }
        let d = self.pinhole().normalized_from_pixel(pixel);
        let w = 1.0 + self.lambda * d.norm_squared();
        // off the central branch (or behind the camera) there is no preimage
        if w <= 0.0 || self.lambda * d.norm_squared() >= 1.0 {
            return Err(UnprojectError::NoConvergence);
        }
        Ok(bearing_from_normalized(&(d / w)))
    }
}
