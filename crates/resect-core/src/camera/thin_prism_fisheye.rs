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

use super::equidistant::{
    prepare_distorted, project_distorted, unproject_all_distorted, unproject_distorted,
    DistortedEquidistant,
};
use super::pinhole::Pinhole;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{CameraModel, UnprojectAll, UnprojectError};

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

impl DistortedEquidistant for ThinPrismFisheye {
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

impl UnprojectAll for ThinPrismFisheye {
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
