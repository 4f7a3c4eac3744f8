//! COLMAP's RAD_TAN_THIN_PRISM_FISHEYE camera, Project Aria's "Fisheye624": the equidistant fisheye projection
//! with a six-term radial polynomial in the angle, followed by tangential and thin prism distortion (Project Aria
//! documentation, "Camera intrinsic models", the FisheyeRadTanThinPrism model; COLMAP's camera model
//! documentation, `RadTanThinPrismFisheyeModel`).
//!
//! ```text
//! m: the equidistant point, θ² = |m|²                     (see [`super::equidistant`])
//! (x, y) = m (1 + k0 θ² + k1 θ⁴ + k2 θ⁶ + k3 θ⁸ + k4 θ¹⁰ + k5 θ¹²),  r² = x² + y²
//! x' = x + 2 p1 x y + p0 (r² + 2x²) + s0 r² + s1 r⁴
//! y' = y + 2 p0 x y + p1 (r² + 2y²) + s2 r² + s3 r⁴
//! pixel = (fx x' + cx, fy y' + cy)
//! ```
//! `project` images every direction less than π from the axis (for z > 0 exactly COLMAP's model);
//! `unproject` inverts the distortion by Newton's method ([`super::invert`]) on its central branch.

use super::equidistant::{
    prepare_distorted, project_distorted, unproject_all_distorted, unproject_distorted,
    DistortedEquidistant,
};
use super::pinhole::Pinhole;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// A Fisheye624 camera: intrinsics (px) and distortion coefficients in COLMAP's order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadTanThinPrismFisheye {
    /// Focal lengths and principal point (px).
    pub pinhole: Pinhole,
    /// k0 k1 k2 k3 k4 k5 p0 p1 s0 s1 s2 s3, as COLMAP orders them.
    pub coefficients: [f64; 12],
}

impl RadTanThinPrismFisheye {
    /// Whether every parameter is finite and the focal lengths positive.
    pub fn is_valid(&self) -> bool {
        self.pinhole.is_valid() && self.coefficients.iter().all(|c| c.is_finite())
    }

    /// The distorted point of an equidistant point and the Jacobian of the distortion.
    pub fn distort_with_jacobian(&self, m: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let [k0, k1, k2, k3, k4, k5, p0, p1, s0, s1, s2, s3] = self.coefficients;
        let t2 = m.norm_squared();
        // the radial factor 1 + Σ k_i θ^(2i+2) and its derivative in θ²
        let factor = 1.0 + t2 * (k0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * (k4 + t2 * k5)))));
        let dfactor =
            k0 + t2 * (2.0 * k1 + t2 * (3.0 * k2 + t2 * (4.0 * k3 + t2 * (5.0 * k4 + t2 * 6.0 * k5))));
        let radial = m * factor;
        let j_radial = Matrix2::identity() * factor + m * m.transpose() * (2.0 * dfactor);
        let (x, y) = (radial.x, radial.y);
        let r2 = x * x + y * y;
        let distorted = Vector2::new(
            x + 2.0 * p1 * x * y + p0 * (r2 + 2.0 * x * x) + r2 * (s0 + s1 * r2),
            y + 2.0 * p0 * x * y + p1 * (r2 + 2.0 * y * y) + r2 * (s2 + s3 * r2),
        );
        // d (s r² + s' r⁴) / d r² for x and for y
        let (px, py) = (s0 + 2.0 * s1 * r2, s2 + 2.0 * s3 * r2);
        let j_tangential = Matrix2::new(
            1.0 + 2.0 * p1 * y + 6.0 * p0 * x + 2.0 * px * x,
            2.0 * p1 * x + 2.0 * p0 * y + 2.0 * px * y,
            2.0 * p0 * y + 2.0 * p1 * x + 2.0 * py * x,
            1.0 + 2.0 * p0 * x + 6.0 * p1 * y + 2.0 * py * y,
        );
        let jacobian = j_tangential * j_radial;
        distorted
            .iter()
            .chain(jacobian.iter())
            .all(|c| c.is_finite())
            .then_some((distorted, jacobian))
    }
}

impl ModelSpec for RadTanThinPrismFisheye {
    const NAME: &'static str = "rad_tan_thin_prism_fisheye";
    const PARAMS: &'static [&'static str] = &[
        "fx", "fy", "cx", "cy", "k0", "k1", "k2", "k3", "k4", "k5", "p0", "p1", "s0", "s1", "s2",
        "s3",
    ];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[
        241.0, 241.5, 319.5, 239.5, 0.03, -0.006, 0.001, -1e-4, 1e-5, -1e-6, 3e-4, -2e-4, 1e-3,
        -2e-4, -5e-4, 1e-4,
    ];
    const COLMAP: &'static [Colmap] = &[Colmap {
        name: "RAD_TAN_THIN_PRISM_FISHEYE",
        params: &[
            "fx", "fy", "cx", "cy", "k0", "k1", "k2", "k3", "k4", "k5", "p0", "p1", "s0", "s1", "s2",
            "s3",
        ],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Value("k0"),
            Value("k1"),
            Value("k2"),
            Value("k3"),
            Value("k4"),
            Value("k5"),
            Value("p0"),
            Value("p1"),
            Value("s0"),
            Value("s1"),
            Value("s2"),
            Value("s3"),
        ],
        written: true,
    }];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, ref rest @ ..] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        let coefficients: [f64; 12] = rest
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

impl CameraModel for RadTanThinPrismFisheye {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        project_distorted(self, point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        project_distorted(self, point)
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        unproject_distorted(self, pixel)
    }
}

impl DistortedEquidistant for RadTanThinPrismFisheye {
    fn pinhole(&self) -> Pinhole {
        self.pinhole
    }

    fn parameters_valid(&self) -> bool {
        self.is_valid()
    }

    fn distortion(&self, m: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.distort_with_jacobian(m)
    }
}

impl UnprojectAll for RadTanThinPrismFisheye {
    /// The distortion's central-branch radius ([`prepare_distorted`]).
    type Prepared = f64;

    fn prepare(&self) -> f64 {
        prepare_distorted(self)
    }

    fn unproject_all(
        &self,
        checked_radius: &f64,
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        unproject_all_distorted(self, *checked_radius, pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_fisheye624_formula_by_hand() {
        let c = [0.3, -0.2, 0.05, 0.01, -0.002, 1e-4, 2e-3, -1e-3, 3e-3, -4e-4, -2e-3, 5e-4];
        let mut params = vec![250.0, 251.0, 320.0, 240.0];
        params.extend(c);
        let cam = RadTanThinPrismFisheye::from_params(&params).unwrap();
        let p = Vector3::new(-0.4, 0.7, 0.9);
        let (a, b) = (p.x / p.z, p.y / p.z);
        let r = f64::hypot(a, b);
        let (u, v) = (a * r.atan() / r, b * r.atan() / r);
        let t2 = u * u + v * v;
        let f = 1.0 + (0..6).map(|i| c[i] * t2.powi(i as i32 + 1)).sum::<f64>();
        let (x, y) = (u * f, v * f);
        let r2 = x * x + y * y;
        let xd = x + 2.0 * c[7] * x * y + c[6] * (r2 + 2.0 * x * x) + c[8] * r2 + c[9] * r2 * r2;
        let yd = y + 2.0 * c[6] * x * y + c[7] * (r2 + 2.0 * y * y) + c[10] * r2 + c[11] * r2 * r2;
        let expected = Vector2::new(250.0 * xd + 320.0, 251.0 * yd + 240.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-10);
        let back = cam.unproject(&expected).unwrap();
        assert!((back - p.normalize()).norm() < 1e-13);
    }
}
