//! The enhanced unified camera model (EUCM) of B. Khomutenko, G. Garcia and P. Martinet, "An enhanced unified
//! camera model", IEEE Robotics and Automation Letters 1(1), 2016, as COLMAP's EUCM model: a central
//! catadioptric or fisheye lens as the projection through a point off the centre of an ellipsoid, both directions
//! in closed form.
//!
//! ```text
//! d = sqrt(β (x² + y²) + z²),  m = (x, y) / (α d + (1 - α) z),  pixel = (fx, fy) m + (cx, cy)
//! the ray of a pixel: (m, m_z),  m_z = (1 - α² β |m|²) / (α sqrt(1 - (2α - 1) β |m|²) + 1 - α)
//! ```
//! with `0 <= α <= 1` and `β > 0`. As COLMAP's, the model images the points with z > 0 (and the pixels whose ray
//! has m_z > 0).

use super::pinhole::{bearing_from_normalized, Pinhole};
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};
use crate::error::Error;

use nalgebra::{Matrix2x3, Vector2, Vector3};

/// An EUCM camera: intrinsics (px) and the shape parameters α and β.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eucm {
    /// Focal lengths and principal point (px).
    pub pinhole: Pinhole,
    /// α, in [0, 1].
    pub alpha: f64,
    /// β, positive.
    pub beta: f64,
}

impl Eucm {
    /// Whether every parameter is finite, the focal lengths and β positive, and α in [0, 1].
    pub fn is_valid(&self) -> bool {
        self.pinhole.is_valid()
            && (0.0..=1.0).contains(&self.alpha)
            && self.beta > 0.0
            && self.beta.is_finite()
    }
}

impl ModelSpec for Eucm {
    const NAME: &'static str = "eucm";
    const PARAMS: &'static [&'static str] = &["fx", "fy", "cx", "cy", "alpha", "beta"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
        ("beta", Positive::Parameter),
    ];
    const EXAMPLE: &'static [f64] = &[460.0, 459.0, 639.5, 479.5, 0.63, 1.04];
    const COLMAP: &'static [Colmap] = &[Colmap {
        name: "EUCM",
        params: &["fx", "fy", "cx", "cy", "alpha", "beta"],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Value("alpha"),
            Value("beta"),
        ],
        written: true,
    }];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, alpha, beta] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        if !(0.0..=1.0).contains(&alpha) {
            return Err(Error::InvalidInput(format!(
                "camera parameter alpha of the eucm model is {alpha}; it must lie in [0, 1]"
            )));
        }
        Ok(Self {
            pinhole: Pinhole::new(fx, fy, cx, cy),
            alpha,
            beta,
        })
    }

    fn params(&self) -> Vec<f64> {
        let k = self.pinhole;
        vec![k.fx, k.fy, k.cx, k.cy, self.alpha, self.beta]
    }
}

impl CameraModel for Eucm {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        if !point.iter().all(|v| v.is_finite()) || point.z <= 0.0 {
            return None;
        }
        // the model is homogeneous: scaled first so that the squares cannot overflow
        let p = point / point.amax();
        let (x, y, z) = (p.x, p.y, p.z);
        let (a, b) = (self.alpha, self.beta);
        let d = (b * (x * x + y * y) + z * z).sqrt();
        let den = a * d + (1.0 - a) * z;
        if den <= 0.0 {
            return None;
        }
        let m = Vector2::new(x / den, y / den);
        // ∂den/∂(x, y, z)
        let g = [a * b * x / d, a * b * y / d, a * z / d + 1.0 - a];
        let jm = Matrix2x3::new(
            1.0 / den - m.x * g[0] / den,
            -m.x * g[1] / den,
            -m.x * g[2] / den,
            -m.y * g[0] / den,
            1.0 / den - m.y * g[1] / den,
            -m.y * g[2] / den,
        ) / point.amax();
        let k = self.pinhole;
        let pixel = k.pixel_from_normalized(&m);
        let jacobian = k.normalized_jacobian() * jm;
        pixel
            .iter()
            .chain(jacobian.iter())
            .all(|v| v.is_finite())
            .then_some((pixel, jacobian))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        let m = self.pinhole.normalized_from_pixel(pixel);
        let (a, b) = (self.alpha, self.beta);
        let r2 = m.norm_squared();
        let radicand = 1.0 - (2.0 * a - 1.0) * b * r2;
        if radicand.is_nan() || radicand < 0.0 || !r2.is_finite() {
            return Err(UnprojectError::NoConvergence);
        }
        let mz = (1.0 - a * a * b * r2) / (a * radicand.sqrt() + 1.0 - a);
        if mz.is_nan() || mz <= 0.0 {
            return Err(UnprojectError::NoConvergence);
        }
        Ok(bearing_from_normalized(&(m / mz)))
    }
}

impl UnprojectAll for Eucm {
    /// Nothing.
    type Prepared = ();

    fn prepare(&self) {}

    /// Every pixel through the closed-form inverse.
    fn unproject_all(
        &self,
        _: &(),
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        with_fallback(self, pixels, none_settled(pixels.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_formula_and_inverts_in_closed_form() {
        let cam = Eucm::from_params(&[400.0, 401.0, 320.0, 240.0, 0.6, 1.1]).unwrap();
        let p = Vector3::new(0.8, -0.5, 0.6);
        let d = (1.1 * (0.64 + 0.25) + 0.36f64).sqrt();
        let den = 0.6 * d + 0.4 * 0.6;
        let expected = Vector2::new(400.0 * 0.8 / den + 320.0, 401.0 * -0.5 / den + 240.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-10);
        assert!((cam.unproject(&expected).unwrap() - p.normalize()).norm() < 1e-14);
        assert!(cam.project(&Vector3::new(1.0, 0.0, -0.1)).is_none());
        assert!(Eucm::from_params(&[400.0, 400.0, 320.0, 240.0, 1.2, 1.0]).is_err());
    }
}
