//! The field-of-view (FOV) camera of F. Devernay and O. Faugeras, "Straight lines have to be straight", Machine
//! Vision and Applications 13(1), 2001, Section 2.3, as COLMAP's FOV model: a one-parameter radial distortion of
//! the normalized image coordinates with a closed-form inverse.
//!
//! ```text
//! n = (x/z, y/z), r = |n|
//! r_d = atan(2 r tan(ω/2)) / ω                            (r_d = r for ω = 0)
//! pixel = (fx, fy) r_d/r n + (cx, cy)
//! r = tan(r_d ω) / (2 tan(ω/2))                           (the inverse, for |r_d ω| < π/2)
//! ```
//! This is the model's formula wherever it is evaluated. COLMAP evaluates it through Taylor series when ω² < 1e-4
//! or r² < 1e-4; its series for ω² < 1e-4 is that of the inverse (`1 + ω² r²/3 - ω²/12` for both directions), so
//! there COLMAP's projection differs from the formula by about ω²/6 of the radius.

use super::pinhole::{bearing_from_normalized, normalize_with_jacobian, Pinhole};
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{checked_bearing, none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};
use crate::error::Error;

use nalgebra::{Matrix2x3, Vector2, Vector3};
use std::f64::consts::FRAC_PI_2;

/// Below this `a r` (see [`Fov::radial_factor`]) the derivative of the factor is taken from its series.
const SERIES_BELOW: f64 = 1e-3;

/// A FOV camera: intrinsics (px) and the field of view ω (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fov {
    /// Focal lengths and principal point (px).
    pub pinhole: Pinhole,
    /// ω (radians), |ω| < π.
    pub omega: f64,
}

impl Fov {
    /// Whether every parameter is finite, the focal lengths positive and |ω| < π.
    pub fn is_valid(&self) -> bool {
        self.pinhole.is_valid() && self.omega.is_finite() && self.omega.abs() < std::f64::consts::PI
    }

    /// `a = 2 tan(ω/2)`.
    fn a(&self) -> f64 {
        2.0 * (0.5 * self.omega).tan()
    }

    /// The factor `r_d/r = atan(a r)/(r ω)` at the radius `r` and `(d factor/d r)/r`.
    fn radial_factor(&self, r: f64) -> (f64, f64) {
        if self.omega == 0.0 {
            return (1.0, 0.0);
        }
        let (a, w) = (self.a(), self.omega);
        let s = a * r;
        if s.abs() < SERIES_BELOW {
            // atan(s)/s = 1 - s²/3 + s⁴/5; (d/dr)/r = a³ (-2/3 + 4 s²/5) / ω
            let s2 = s * s;
            let factor = a / w * (1.0 - s2 / 3.0 + s2 * s2 / 5.0);
            return (factor, a * a * a / w * (-2.0 / 3.0 + 0.8 * s2));
        }
        let factor = s.atan() / (r * w);
        let derivative = (a / (w * (1.0 + s * s)) - factor) / r;
        (factor, derivative / r)
    }
}

impl ModelSpec for Fov {
    const NAME: &'static str = "fov";
    const PARAMS: &'static [&'static str] = &["fx", "fy", "cx", "cy", "omega"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[520.0, 521.0, 319.5, 239.5, 0.92];
    const COLMAP: &'static [Colmap] = &[Colmap {
        name: "FOV",
        params: &["fx", "fy", "cx", "cy", "omega"],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Value("omega"),
        ],
        written: true,
    }];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, omega] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        if omega.abs() >= std::f64::consts::PI {
            return Err(Error::InvalidInput(format!(
                "camera parameter omega of the fov model is {omega}; the field of view must lie in (-pi, pi) \
                 radians"
            )));
        }
        Ok(Self {
            pinhole: Pinhole::new(fx, fy, cx, cy),
            omega,
        })
    }

    fn params(&self) -> Vec<f64> {
        let k = self.pinhole;
        vec![k.fx, k.fy, k.cx, k.cy, self.omega]
    }
}

impl CameraModel for Fov {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (n, jn) = normalize_with_jacobian(point)?;
        let (factor, h) = self.radial_factor(n.norm());
        // d (factor n)/d n = factor I + h n nᵀ
        let jd = nalgebra::Matrix2::identity() * factor + n * n.transpose() * h;
        let k = self.pinhole;
        let pixel = k.pixel_from_normalized(&(n * factor));
        let jacobian = k.normalized_jacobian() * jd * jn;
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
        let d = self.pinhole.normalized_from_pixel(pixel);
        let rd = d.norm();
        if self.omega == 0.0 || rd == 0.0 {
            return Ok(bearing_from_normalized(&d));
        }
        let angle = rd * self.omega;
        if angle.abs() >= FRAC_PI_2 {
            return Err(UnprojectError::NoConvergence);
        }
        // r/r_d = tan(r_d ω)/(r_d a)
        let n = d * (angle.tan() / (rd * self.a()));
        Ok(bearing_from_normalized(&n))
    }
}

impl UnprojectAll for Fov {
    /// `1 / a` with `a = 2 tan(ω/2)`, or `None` when the camera takes no closed-form pass (ω = 0, a parameter
    /// not finite). (An `Option` rather than a NaN, so that a camera equals itself.)
    type Prepared = Option<f64>;

    fn prepare(&self) -> Option<f64> {
        (self.is_valid() && self.omega != 0.0).then(|| 1.0 / self.a())
    }

    /// Every pixel through the closed-form inverse, one tangent each; the centre, pixels past the field of view
    /// and any value out of range through [`CameraModel::unproject`].
    fn unproject_all(
        &self,
        per_a: &Option<f64>,
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        let Some(per_a) = *per_a else {
            return with_fallback(self, pixels, none_settled(pixels.len()));
        };
        let mut bearings = Vec::with_capacity(pixels.len());
        let mut unsettled = Vec::new();
        for (i, pixel) in pixels.iter().enumerate() {
            let d = self.pinhole.normalized_from_pixel(pixel);
            let rd = d.norm();
            let angle = rd * self.omega;
            // r = tan(r_d ω) / a; the bearing (x, y, 1) r / r_d normalized
            let r = angle.tan() * per_a;
            let n = d * (r / rd);
            let bearing = Vector3::new(n.x, n.y, 1.0) / (r * r + 1.0).sqrt();
            if rd > 0.0 && rd < 1e100 && angle.abs() < FRAC_PI_2 && checked_bearing(bearing).is_ok() {
                bearings.push(bearing);
            } else {
                bearings.push(Vector3::zeros());
                unsettled.push(i);
            }
        }
        with_fallback(self, pixels, (bearings, unsettled))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_without_distortion_equals_itself() {
        // what is prepared for the batch must compare equal (a NaN would make the camera unequal to its copy)
        let cam = crate::camera::Camera::from_params("fov", &[500.0, 505.0, 320.0, 240.0, 0.0], None);
        let cam = cam.unwrap();
        assert_eq!(cam, cam.clone());
    }

    #[test]
    fn matches_the_formula_and_inverts_in_closed_form() {
        let cam = Fov::from_params(&[500.0, 505.0, 320.0, 240.0, 0.9]).unwrap();
        let p = Vector3::new(0.6, -0.35, 1.1);
        let (a, b) = (p.x / p.z, p.y / p.z);
        let r = f64::hypot(a, b);
        let f = (2.0 * r * 0.45f64.tan()).atan() / (0.9 * r);
        let expected = Vector2::new(500.0 * f * a + 320.0, 505.0 * f * b + 240.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-10);
        assert!((cam.unproject(&expected).unwrap() - p.normalize()).norm() < 1e-14);
        // near the axis the series and the formula agree
        let near = Vector3::new(1e-5, 2e-5, 1.0);
        let (q, _) = cam.project_with_jacobian(&near).unwrap();
        assert!((cam.unproject(&q).unwrap() - near.normalize()).norm() < 1e-15);
        assert!(Fov::from_params(&[500.0, 500.0, 320.0, 240.0, 3.2]).is_err());
        // beyond r_d ω = π/2 no direction is imaged
        let far = Vector2::new(320.0 + 500.0 * 1.8, 240.0);
        assert_eq!(cam.unproject(&far), Err(UnprojectError::NoConvergence));
    }
}
