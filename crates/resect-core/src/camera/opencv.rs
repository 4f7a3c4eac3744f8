//! OpenCV's camera model: pinhole intrinsics with radial-tangential distortion, rational radial terms, thin prism
//! terms and a tilted sensor, exactly as `cv::projectPoints` defines it with up to 14 coefficients (OpenCV
//! documentation, module `calib3d`, "Camera Calibration and 3D Reconstruction"; the model follows Brown 1966 and
//! Heikkilae 2000, IEEE TPAMI 22(10), with the rational, thin prism and tilted models of OpenCV's
//! `CALIB_RATIONAL_MODEL`, `CALIB_THIN_PRISM_MODEL` and `CALIB_TILTED_MODEL`; the tilt follows A. Louhichi et
//! al., "Self-calibration of Scheimpflug cameras", 2007).
//!
//! ```text
//! x' = x/z, y' = y/z, r² = x'² + y'²
//! x'' = x' (1 + k1 r² + k2 r⁴ + k3 r⁶)/(1 + k4 r² + k5 r⁴ + k6 r⁶) + 2 p1 x'y' + p2 (r² + 2x'²) + s1 r² + s2 r⁴
//! y'' = y' (1 + k1 r² + k2 r⁴ + k3 r⁶)/(1 + k4 r² + k5 r⁴ + k6 r⁶) + p1 (r² + 2y'²) + 2 p2 x'y' + s3 r² + s4 r⁴
//! (x''', y''', 1) ∝ T(τx, τy) (x'', y'', 1)
//! u = fx x''' + skew y''' + cx,  v = fy y''' + cy
//! ```
//! with the tilt homography `T = P R` of OpenCV's `computeTiltProjectionMatrix`: `R = R_y(τy) R_x(τx)` and
//! `P = [[R₂₂, 0, -R₀₂], [0, R₂₂, -R₁₂], [0, 0, 1]]`. OpenCV ignores the skew entry `K[0][1]`; with `skew = 0`
//! (what [`OpenCv::new`] sets) this model is OpenCV's.
//!
//! `project` follows OpenCV and images every point with z > 0, even beyond the turning point of a strong
//! distortion where the map folds over; `unproject` returns the preimage on the unfolded branch only and
//! reports `NoConvergence` where there is none.

use super::distortion::BrownDistortion;
use super::pinhole::{bearing_from_normalized, normalize_with_jacobian, Pinhole};
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// OpenCV intrinsics (pixels) and distortion coefficients (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenCv {
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Skew (px); OpenCV has none, keep 0 to match it.
    pub skew: f64,
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// Tangential coefficient p1.
    pub p1: f64,
    /// Tangential coefficient p2.
    pub p2: f64,
    /// Radial coefficient of r⁶.
    pub k3: f64,
    /// Rational denominator coefficient of r².
    pub k4: f64,
    /// Rational denominator coefficient of r⁴.
    pub k5: f64,
    /// Rational denominator coefficient of r⁶.
    pub k6: f64,
    /// Thin prism coefficients: s1 r² + s2 r⁴ on x'', s3 r² + s4 r⁴ on y''.
    pub s1: f64,
    /// See `s1`.
    pub s2: f64,
    /// See `s1`.
    pub s3: f64,
    /// See `s1`.
    pub s4: f64,
    /// Sensor tilt about the x axis (radians).
    pub tau_x: f64,
    /// Sensor tilt about the y axis (radians).
    pub tau_y: f64,
}

impl OpenCv {
    /// An OpenCV camera without skew; `dist` in OpenCV's order k1 k2 p1 p2 k3 k4 k5 k6.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, dist: [f64; 8]) -> Self {
        let [k1, k2, p1, p2, k3, k4, k5, k6] = dist;
        Self {
            fx,
            fy,
            cx,
            cy,
            skew: 0.0,
            k1,
            k2,
            p1,
            p2,
            k3,
            k4,
            k5,
            k6,
            s1: 0.0,
            s2: 0.0,
            s3: 0.0,
            s4: 0.0,
            tau_x: 0.0,
            tau_y: 0.0,
        }
    }

    /// An OpenCV camera without skew from OpenCV's `distCoeffs`: 4, 5, 8, 12 or 14 of k1 k2 p1 p2 k3 k4 k5 k6
    /// s1 s2 s3 s4 τx τy, the missing ones 0; `None` for another count.
    pub fn from_dist(fx: f64, fy: f64, cx: f64, cy: f64, dist: &[f64]) -> Option<Self> {
        if !matches!(dist.len(), 4 | 5 | 8 | 12 | 14) {
            return None;
        }
        let mut d = [0.0; 14];
        d[..dist.len()].copy_from_slice(dist);
        let [k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4, tau_x, tau_y] = d;
        Some(Self {
            s1,
            s2,
            s3,
            s4,
            tau_x,
            tau_y,
            ..Self::new(fx, fy, cx, cy, [k1, k2, p1, p2, k3, k4, k5, k6])
        })
    }

    /// The distortion coefficients in OpenCV's order k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4 τx τy.
    pub fn dist(&self) -> [f64; 14] {
        [
            self.k1, self.k2, self.p1, self.p2, self.k3, self.k4, self.k5, self.k6, self.s1,
            self.s2, self.s3, self.s4, self.tau_x, self.tau_y,
        ]
    }

    /// Whether the sensor is tilted (τx or τy not 0).
    pub fn is_tilted(&self) -> bool {
        self.tau_x != 0.0 || self.tau_y != 0.0
    }

    /// The tilt homography T of OpenCV's `computeTiltProjectionMatrix` (see the module documentation).
    pub fn tilt(&self) -> Matrix3<f64> {
        let (sx, cx) = self.tau_x.sin_cos();
        let (sy, cy) = self.tau_y.sin_cos();
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, sx, 0.0, -sx, cx);
        let ry = Matrix3::new(cy, 0.0, -sy, 0.0, 1.0, 0.0, sy, 0.0, cy);
        let r = ry * rx;
        let p = Matrix3::new(
            r[(2, 2)],
            0.0,
            -r[(0, 2)],
            0.0,
            r[(2, 2)],
            -r[(1, 2)],
            0.0,
            0.0,
            1.0,
        );
        p * r
    }

    /// The tilted point of distorted normalized coordinates and its 2 x 2 Jacobian (the identity without tilt);
    /// `None` where the homography sends the point to infinity.
    fn tilted_with_jacobian(&self, d: &Vector2<f64>) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        if !self.is_tilted() {
            return Some((*d, Matrix2::identity()));
        }
        let t = self.tilt();
        let h = t * Vector3::new(d.x, d.y, 1.0);
        if h.z == 0.0 || !h.z.is_finite() {
            return None;
        }
        let q = Vector2::new(h.x / h.z, h.y / h.z);
        let j = Matrix2::new(
            (t[(0, 0)] - q.x * t[(2, 0)]) / h.z,
            (t[(0, 1)] - q.x * t[(2, 1)]) / h.z,
            (t[(1, 0)] - q.y * t[(2, 0)]) / h.z,
            (t[(1, 1)] - q.y * t[(2, 1)]) / h.z,
        );
        Some((q, j))
    }

    /// The distorted normalized coordinates of a tilted point (the inverse of the tilt homography).
    fn untilted(&self, q: &Vector2<f64>) -> Result<Vector2<f64>, UnprojectError> {
        if !self.is_tilted() {
            return Ok(*q);
        }
        let inverse = self.tilt().try_inverse().ok_or(UnprojectError::NotFinite)?;
        let h = inverse * Vector3::new(q.x, q.y, 1.0);
        let d = Vector2::new(h.x / h.z, h.y / h.z);
        if d.iter().all(|v| v.is_finite()) {
            Ok(d)
        } else {
            Err(UnprojectError::NoConvergence)
        }
    }

    /// The pinhole part (K).
    pub fn pinhole(&self) -> Pinhole {
        Pinhole {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            skew: self.skew,
        }
    }

    /// The distortion as a [`BrownDistortion`].
    pub fn distortion(&self) -> BrownDistortion {
        BrownDistortion {
            k1: self.k1,
            k2: self.k2,
            k3: self.k3,
            k4: self.k4,
            k5: self.k5,
            k6: self.k6,
            p1: self.p1,
            p2: self.p2,
            s1: self.s1,
            s2: self.s2,
            s3: self.s3,
            s4: self.s4,
        }
    }

    /// Whether every parameter is finite and the focal lengths are non-zero.
    pub fn is_valid(&self) -> bool {
        self.pinhole().is_valid() && self.dist().iter().all(|v| v.is_finite())
    }

    /// The undistorted normalized coordinates (x/z, y/z) of a pixel.
    pub fn normalized_from_pixel(
        &self,
        pixel: &Vector2<f64>,
    ) -> Result<Vector2<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        let tilted = self.pinhole().normalized_from_pixel(pixel);
        self.distortion().undistort(&self.untilted(&tilted)?)
    }

    /// The pixel of undistorted normalized coordinates (x/z, y/z).
    pub fn pixel_from_normalized(&self, n: &Vector2<f64>) -> Option<Vector2<f64>> {
        let d = self.distortion().distort(n)?;
        let (q, _) = self.tilted_with_jacobian(&d)?;
        Some(self.pinhole().pixel_from_normalized(&q))
    }
}

impl ModelSpec for OpenCv {
    const NAME: &'static str = "opencv";
    const PARAMS: &'static [&'static str] = &[
        "fx", "fy", "cx", "cy", "skew", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2",
        "s3", "s4", "tau_x", "tau_y",
    ];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[
        1200.0, 1190.0, 639.5, 479.5, 0.0, -0.21, 0.08, 0.001, -0.0005, 0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    const COLMAP: &'static [Colmap] = &[
        Colmap {
            name: "SIMPLE_RADIAL",
            params: &["f", "cx", "cy", "k"],
            ours: &[
                Value("f"),
                Value("f"),
                Pixel("cx"),
                Pixel("cy"),
                Zero,
                Value("k"),
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
            ],
            written: false,
        },
        Colmap {
            name: "RADIAL",
            params: &["f", "cx", "cy", "k1", "k2"],
            ours: &[
                Value("f"),
                Value("f"),
                Pixel("cx"),
                Pixel("cy"),
                Zero,
                Value("k1"),
                Value("k2"),
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
            ],
            written: false,
        },
        Colmap {
            name: "OPENCV",
            params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
            ours: &[
                Value("fx"),
                Value("fy"),
                Pixel("cx"),
                Pixel("cy"),
                Zero,
                Value("k1"),
                Value("k2"),
                Value("p1"),
                Value("p2"),
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
            ],
            written: true,
        },
        Colmap {
            name: "FULL_OPENCV",
            params: &[
                "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6",
            ],
            ours: &[
                Value("fx"),
                Value("fy"),
                Pixel("cx"),
                Pixel("cy"),
                Zero,
                Value("k1"),
                Value("k2"),
                Value("p1"),
                Value("p2"),
                Value("k3"),
                Value("k4"),
                Value("k5"),
                Value("k6"),
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
                Zero,
            ],
            written: true,
        },
    ];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, skew, ref dist @ ..] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        match Self::from_dist(fx, fy, cx, cy, dist) {
            Some(model) if dist.len() == 14 => Ok(Self { skew, ..model }),
            _ => Err(wrong_count(Self::NAME, Self::PARAMS, params.len())),
        }
    }

    fn params(&self) -> Vec<f64> {
        let mut params = vec![self.fx, self.fy, self.cx, self.cy, self.skew];
        params.extend(self.dist());
        params
    }
}

impl CameraModel for OpenCv {
    /// The pinhole part when every distortion coefficient is zero and the sensor is not tilted.
    fn as_pinhole(&self) -> Option<Pinhole> {
        (self.distortion().is_zero() && !self.is_tilted()).then(|| self.pinhole())
    }

    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        let (n, _) = normalize_with_jacobian(point)?;
        self.pixel_from_normalized(&n)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (n, jn) = normalize_with_jacobian(point)?;
        let (d, jd) = self.distortion().distort_with_jacobian(&n)?;
        let (q, jt) = self.tilted_with_jacobian(&d)?;
        let k = self.pinhole();
        Some((
            k.pixel_from_normalized(&q),
            k.normalized_jacobian() * jt * jd * jn,
        ))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        self.normalized_from_pixel(pixel)
            .map(|n| bearing_from_normalized(&n))
    }
}

impl UnprojectAll for OpenCv {
    /// [`BrownDistortion::invertible_radius`].
    type Prepared = f64;

    fn prepare(&self) -> f64 {
        self.distortion().invertible_radius()
    }

    /// Without distortion as the pinhole; else [`BrownDistortion::undistort_all`] (of the untilted coordinates
    /// on a tilted sensor) with the per-point solver for the points it leaves.
    fn unproject_all(
        &self,
        radius: &f64,
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if let Some(pinhole) = self.as_pinhole() {
            return pinhole.unproject_all(&(), pixels);
        }
        if !self.is_valid() {
            return with_fallback(self, pixels, none_settled(pixels.len()));
        }
        let k = self.pinhole();
        let distorted: Vec<Vector2<f64>> = match self.is_tilted() {
            // the tilt undone first (its homography inverted once), then the distortion as without it
            true => {
                let Some(inverse) = self.tilt().try_inverse() else {
                    return with_fallback(self, pixels, none_settled(pixels.len()));
                };
                pixels
                    .iter()
                    .map(|p| {
                        let q = k.normalized_from_pixel(p);
                        let h = inverse * Vector3::new(q.x, q.y, 1.0);
                        Vector2::new(h.x / h.z, h.y / h.z)
                    })
                    .collect()
            }
            false => pixels.iter().map(|p| k.normalized_from_pixel(p)).collect(),
        };
        let bearings = self.distortion().undistort_all(*radius, &distorted);
        with_fallback(self, pixels, bearings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_opencv_formula_by_hand() {
        let cam = OpenCv::new(
            800.0,
            780.0,
            320.0,
            240.0,
            [-0.28, 0.07, 1e-3, -5e-4, 0.01, 0.02, -0.003, 0.0004],
        );
        let p = Vector3::new(0.4, -0.3, 2.0);
        let (x, y) = (0.2, -0.15);
        let r2: f64 = x * x + y * y;
        let radial = (1.0 - 0.28 * r2 + 0.07 * r2 * r2 + 0.01 * r2.powi(3))
            / (1.0 + 0.02 * r2 - 0.003 * r2 * r2 + 0.0004 * r2.powi(3));
        let xd = x * radial + 2.0 * 1e-3 * x * y - 5e-4 * (r2 + 2.0 * x * x);
        let yd = y * radial + 1e-3 * (r2 + 2.0 * y * y) + 2.0 * -5e-4 * x * y;
        let expected = Vector2::new(800.0 * xd + 320.0, 780.0 * yd + 240.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-12);
    }

    #[test]
    fn behind_the_camera_and_bad_parameters() {
        let cam = OpenCv::new(800.0, 800.0, 320.0, 240.0, [0.0; 8]);
        assert!(cam.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(cam
            .project_with_jacobian(&Vector3::new(0.0, 0.0, 0.0))
            .is_none());
        let mut bad = cam;
        bad.k2 = f64::NAN;
        assert!(!bad.is_valid());
        assert_eq!(
            bad.unproject(&Vector2::new(1.0, 2.0)),
            Err(UnprojectError::NotFinite)
        );
        let mut zero = cam;
        zero.fy = 0.0;
        assert!(!zero.is_valid());
    }
}
