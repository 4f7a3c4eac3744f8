//! COLMAP's THIN_PRISM_FISHEYE camera: the equidistant fisheye projection followed by radial (four terms),
//! tangential and thin prism distortion (J. Weng, P. Cohen and M. Herniou, "Camera calibration with distortion
//! models and accuracy evaluation", IEEE TPAMI 14(10), 1992; COLMAP's camera model documentation,
//! `ThinPrismFisheyeCameraModel`).
//!
//! ```text
//! m = (u, v): the equidistant point, |m| = θ              (see [`super::equidistant`])
//! r² = u² + v², radial = k1 r² + k2 r⁴ + k3 r⁶ + k4 r⁸
//! u' = u (1 + radial) + 2 p1 u v + p2 (r² + 2u²) + sx1 r²
//! v' = v (1 + radial) + 2 p2 u v + p1 (r² + 2v²) + sy1 r²
//! pixel = (fx u' + cx, fy v' + cy)
//! ```
//! `project` images every direction less than π from the axis (for z > 0 exactly COLMAP's model);
//! `unproject` inverts the distortion by Newton's method ([`super::invert`]) on its central branch.

use super::equidistant::{bearing_from_equidistant, equidistant_with_jacobian};
use super::invert::{central_branch_radius, invert_distortion, invert_distortion_beyond};
use super::pinhole::Pinhole;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{checked_bearing, none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// A thin prism fisheye camera: intrinsics (px) and distortion coefficients in COLMAP's order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThinPrismFisheye {
    /// Focal lengths and principal point (px).
    pub pinhole: Pinhole,
    /// k1 k2 p1 p2 k3 k4 sx1 sy1, as COLMAP orders them.
    pub coefficients: [f64; 8],
}

impl ThinPrismFisheye {
    /// Whether every parameter is finite and the focal lengths positive.
    pub fn is_valid(&self) -> bool {
        self.pinhole.is_valid() && self.coefficients.iter().all(|c| c.is_finite())
    }

    /// The distorted point of an equidistant point and the Jacobian of the distortion.
    pub fn distort_with_jacobian(&self, m: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let [k1, k2, p1, p2, k3, k4, sx1, sy1] = self.coefficients;
        let (u, v) = (m.x, m.y);
        let r2 = u * u + v * v;
        let radial = r2 * (k1 + r2 * (k2 + r2 * (k3 + r2 * k4)));
        // d radial / d r²
        let dradial = k1 + r2 * (2.0 * k2 + r2 * (3.0 * k3 + r2 * 4.0 * k4));
        let distorted = Vector2::new(
            u * (1.0 + radial) + 2.0 * p1 * u * v + p2 * (r2 + 2.0 * u * u) + sx1 * r2,
            v * (1.0 + radial) + 2.0 * p2 * u * v + p1 * (r2 + 2.0 * v * v) + sy1 * r2,
        );
        let jacobian = Matrix2::new(
            1.0 + radial + 2.0 * dradial * u * u + 2.0 * p1 * v + 6.0 * p2 * u + 2.0 * sx1 * u,
            2.0 * dradial * u * v + 2.0 * p1 * u + 2.0 * p2 * v + 2.0 * sx1 * v,
            2.0 * dradial * u * v + 2.0 * p2 * v + 2.0 * p1 * u + 2.0 * sy1 * u,
            1.0 + radial + 2.0 * dradial * v * v + 2.0 * p2 * u + 6.0 * p1 * v + 2.0 * sy1 * v,
        );
        distorted
            .iter()
            .chain(jacobian.iter())
            .all(|c| c.is_finite())
            .then_some((distorted, jacobian))
    }
}

impl ModelSpec for ThinPrismFisheye {
    const NAME: &'static str = "thin_prism_fisheye";
    const PARAMS: &'static [&'static str] = &[
        "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1",
    ];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[
        390.0, 391.0, 639.5, 479.5, 0.03, -0.004, 2e-4, -1e-4, 1e-4, -1e-5, 3e-4, -2e-4,
    ];
    const COLMAP: &'static [Colmap] = &[Colmap {
        name: "THIN_PRISM_FISHEYE",
        params: &[
            "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1",
        ],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Value("k1"),
            Value("k2"),
            Value("p1"),
            Value("p2"),
            Value("k3"),
            Value("k4"),
            Value("sx1"),
            Value("sy1"),
        ],
        written: true,
    }];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, ref rest @ ..] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        let coefficients: [f64; 8] = rest
            .try_into()
            .map_err(|_| wrong_count(Self::NAME, Self::PARAMS, params.len()))?;
        Ok(Self {
            pinhole: Pinhole::new(fx, fy, cx, cy),
            coefficients,
        })
    }

    fn params(&self) -> Vec<f64> {
        let k = self.pinhole;
        let mut params = vec![k.fx, k.fy, k.cx, k.cy];
        params.extend(self.coefficients);
        params
    }
}

impl CameraModel for ThinPrismFisheye {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (m, jm) = equidistant_with_jacobian(point)?;
        let (d, jd) = self.distort_with_jacobian(&m)?;
        let k = self.pinhole;
        Some((
            k.pixel_from_normalized(&d),
            k.normalized_jacobian() * jd * jm,
        ))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        let distorted = self.pinhole.normalized_from_pixel(pixel);
        let m = invert_distortion(|m| self.distort_with_jacobian(m), &distorted)?;
        bearing_from_equidistant(&m).ok_or(UnprojectError::NoConvergence)
    }
}

impl UnprojectAll for ThinPrismFisheye {
    /// [`central_branch_radius`] of the distortion out to an equidistant radius of pi (every direction the
    /// model images), or 0 for a camera whose parameters are not finite.
    type Prepared = f64;

    fn prepare(&self) -> f64 {
        match self.is_valid() {
            true => central_branch_radius(|m| self.distort_with_jacobian(m), std::f64::consts::PI),
            false => 0.0,
        }
    }

    /// Every pixel through the per-point solver, which checks the branch only beyond the prepared radius.
    fn unproject_all(
        &self,
        checked_radius: &f64,
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if !self.is_valid() {
            return with_fallback(self, pixels, none_settled(pixels.len()));
        }
        pixels
            .iter()
            .enumerate()
            .map(|(i, pixel)| {
                let distorted = self.pinhole.normalized_from_pixel(pixel);
                invert_distortion_beyond(|m| self.distort_with_jacobian(m), &distorted, *checked_radius)
                    .and_then(|m| bearing_from_equidistant(&m).ok_or(UnprojectError::NoConvergence))
                    .and_then(checked_bearing)
                    .map_err(|e| (i, e))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_colmaps_formula_by_hand() {
        let cam = ThinPrismFisheye::from_params(&[
            400.0, 410.0, 320.0, 240.0, 0.05, -0.01, 1e-3, -2e-3, 0.002, -3e-4, 4e-3, -5e-3,
        ])
        .unwrap();
        let p = Vector3::new(0.5, -0.3, 1.2);
        let (a, b) = (p.x / p.z, p.y / p.z);
        let r = f64::hypot(a, b);
        let (u, v) = (a * r.atan() / r, b * r.atan() / r);
        let r2 = u * u + v * v;
        let radial = 0.05 * r2 - 0.01 * r2.powi(2) + 0.002 * r2.powi(3) - 3e-4 * r2.powi(4);
        let du = u * radial + 2.0 * 1e-3 * u * v - 2e-3 * (r2 + 2.0 * u * u) + 4e-3 * r2;
        let dv = v * radial + 2.0 * -2e-3 * u * v + 1e-3 * (r2 + 2.0 * v * v) - 5e-3 * r2;
        let expected = Vector2::new(400.0 * (u + du) + 320.0, 410.0 * (v + dv) + 240.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-10);
        let back = cam.unproject(&expected).unwrap();
        assert!((back - p.normalize()).norm() < 1e-13);
    }
}
