//! The fisheye camera of OpenCV's `cv::fisheye` module and COLMAP's `OPENCV_FISHEYE` (and its special cases
//! `SIMPLE_RADIAL_FISHEYE`, `RADIAL_FISHEYE`, `SIMPLE_FISHEYE` and `FISHEYE`): the Kannala-Brandt
//! polynomial in the angle of incidence (J. Kannala and S. S. Brandt, "A generic camera model and calibration
//! method for conventional, wide-angle, and fish-eye lenses", IEEE TPAMI 28(8), 2006; OpenCV documentation,
//! `calib3d` "Fisheye camera model").
//!
//! ```text
//! ρ = sqrt(x² + y²), θ = atan2(ρ, z)                      (OpenCV: θ = atan(r), r = ρ/z, the same for z > 0)
//! θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸)
//! (x', y') = θ_d/ρ (x, y)                                 (= θ_d/r (x/z, y/z); limit (x, y)/z as ρ -> 0)
//! u = fx x' + cx,  v = fy y' + cy
//! ```
//!
//! Domain (a decision): the model images every direction whose angle θ from the optical axis lies in
//! `[0, θ_max)`, where `θ_max <= π` is the first angle where `dθ_d/dθ` vanishes ([`Fisheye::max_angle`]). So points
//! with z <= 0 are imaged when the lens covers more than a hemisphere, and `project` and `unproject` are exact
//! inverses on that domain; beyond it `project` returns `None` and `unproject` returns `NoConvergence`. For
//! z > 0 this is exactly OpenCV's and COLMAP's model (they use `atan(r)` and cannot represent z <= 0). The skew
//! `alpha` of `cv::fisheye` is not supported (it is 0 in COLMAP and in most calibrations).

use super::lanes::{self, Lanes, NEWTON_STEPS, NEWTON_TOLERANCE};
use super::pinhole::Pinhole;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2x3, Vector2, Vector3};
use std::f64::consts::PI;
use wide::f64x8;

/// Maximum number of Newton iterations when inverting θ_d(θ).
const MAX_ITERATIONS: usize = 50;

/// A Kannala-Brandt fisheye camera. The fields are private because the monotone range of the polynomial is
/// computed once at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fisheye {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    k: [f64; 4],
    theta_max: f64,
}

impl Fisheye {
    /// A fisheye camera from its intrinsics (px) and the coefficients k1 k2 k3 k4.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, k: [f64; 4]) -> Self {
        Self {
            fx,
            fy,
            cx,
            cy,
            k,
            theta_max: monotone_limit(&k),
        }
    }

    /// Focal length along x (px).
    pub fn fx(&self) -> f64 {
        self.fx
    }

    /// Focal length along y (px).
    pub fn fy(&self) -> f64 {
        self.fy
    }

    /// Principal point x (px).
    pub fn cx(&self) -> f64 {
        self.cx
    }

    /// Principal point y (px).
    pub fn cy(&self) -> f64 {
        self.cy
    }

    /// The distortion coefficients k1 k2 k3 k4.
    pub fn k(&self) -> [f64; 4] {
        self.k
    }

    /// The pinhole part (K, without skew).
    pub fn pinhole(&self) -> Pinhole {
        Pinhole::new(self.fx, self.fy, self.cx, self.cy)
    }

    /// The largest angle from the optical axis (radians, at most π) up to which θ_d(θ) increases, so that the
    /// model is invertible; `NaN` for non-finite coefficients.
    pub fn max_angle(&self) -> f64 {
        self.theta_max
    }

    /// Whether every parameter is finite and the focal lengths are non-zero.
    pub fn is_valid(&self) -> bool {
        self.pinhole().is_valid() && self.k.iter().all(|v| v.is_finite()) && self.theta_max > 0.0
    }

    /// θ_d(θ) and its derivative, for one angle or lanes of angles.
    #[inline(always)]
    fn distorted_angle<T: Lanes>(&self, theta: T) -> (T, T) {
        let [k1, k2, k3, k4] = self.k;
        let t2 = theta * theta;
        let poly = t2 * (t2 * (t2 * (t2 * k4 + k3) + k2) + k1) + 1.0;
        let dpoly = t2 * (t2 * (t2 * (t2 * 9.0 * k4 + 7.0 * k3) + 5.0 * k2) + 3.0 * k1) + 1.0;
        (theta * poly, dpoly)
    }

    /// The angles θ in `(0, θ_max)` of eight distorted angles θ_d at once, and the mask of the lanes that settled
    /// there: Newton's method from one fixed-point step `θ = θ_d / poly(θ_d)`, until the residual is below
    /// [`NEWTON_TOLERANCE`] (relative to `max(1, θ_d)`), at most [`NEWTON_STEPS`].
    fn undistort_angle_lanes(&self, theta_d: f64x8) -> (f64x8, f64x8) {
        let (start, _) = self.distorted_angle(theta_d);
        let mut theta = theta_d * theta_d / start;
        let tolerance = theta_d.max(f64x8::ONE) * NEWTON_TOLERANCE;
        let mut settled = f64x8::ZERO;
        for step in 0..=NEWTON_STEPS {
            let (d, dd) = self.distorted_angle(theta);
            let e = d - theta_d;
            settled |= e.abs().simd_le(tolerance);
            if settled.all() || step == NEWTON_STEPS {
                break;
            }
            theta = settled.select(theta, theta - e / dd);
        }
        let inside = theta.simd_gt(f64x8::ZERO) & theta.simd_lt(f64x8::splat(self.theta_max));
        (theta, settled & inside)
    }

    /// The angle θ in `[0, θ_max)` with θ_d(θ) = `theta_d`: Newton's method safeguarded by bisection on the
    /// monotone bracket.
    fn undistort_angle(&self, theta_d: f64) -> Result<f64, UnprojectError> {
        let tolerance = 1e-14 * theta_d.max(1.0);
        let (mut lo, mut hi) = (0.0, self.theta_max);
        let (d_hi, _) = self.distorted_angle(hi);
        if theta_d >= d_hi || d_hi.is_nan() {
            return Err(UnprojectError::NoConvergence);
        }
        let mut theta = theta_d.min(0.5 * (lo + hi));
        for _ in 0..MAX_ITERATIONS {
            let (d, dd) = self.distorted_angle(theta);
            let residual = d - theta_d;
            if residual.abs() <= tolerance {
                return Ok(theta);
            }
            if residual > 0.0 {
                hi = theta;
            } else {
                lo = theta;
            }
            let newton = theta - residual / dd;
            theta = if dd > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
        }
        let (d, _) = self.distorted_angle(theta);
        if (d - theta_d).abs() <= tolerance {
            Ok(theta)
        } else {
            Err(UnprojectError::NoConvergence)
        }
    }
}

/// The first angle in (0, π] where dθ_d/dθ = 1 + 3k1θ² + 5k2θ⁴ + 7k3θ⁶ + 9k4θ⁸ stops being positive, or π.
fn monotone_limit(k: &[f64; 4]) -> f64 {
    if !k.iter().all(|v| v.is_finite()) {
        return f64::NAN;
    }
    let derivative = |theta: f64| {
        let t2 = theta * theta;
        1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
    };
    const STEPS: usize = 512;
    let mut prev = 0.0;
    for i in 1..=STEPS {
        let theta = PI * i as f64 / STEPS as f64;
        if derivative(theta) <= 0.0 {
            let (mut lo, mut hi) = (prev, theta);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if derivative(mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        prev = theta;
    }
    PI
}

impl ModelSpec for Fisheye {
    const NAME: &'static str = "fisheye";
    const PARAMS: &'static [&'static str] = &["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[380.0, 381.0, 639.5, 479.5, 0.05, -0.01, 0.002, -0.0005];
    const COLMAP: &'static [Colmap] = &[
    Colmap {
        name: "OPENCV_FISHEYE",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Value("k1"),
            Value("k2"),
            Value("k3"),
            Value("k4"),
        ],
        written: true,
    },
    Colmap {
        name: "SIMPLE_RADIAL_FISHEYE",
        params: &["f", "cx", "cy", "k"],
        ours: &[
            Value("f"),
            Value("f"),
            Pixel("cx"),
            Pixel("cy"),
            Value("k"),
            Zero,
            Zero,
            Zero,
        ],
        written: false,
    },
    Colmap {
        name: "RADIAL_FISHEYE",
        params: &["f", "cx", "cy", "k1", "k2"],
        ours: &[
            Value("f"),
            Value("f"),
            Pixel("cx"),
            Pixel("cy"),
            Value("k1"),
            Value("k2"),
            Zero,
            Zero,
        ],
        written: false,
    },
    Colmap {
        name: "SIMPLE_FISHEYE",
        params: &["f", "cx", "cy"],
        ours: &[
            Value("f"),
            Value("f"),
            Pixel("cx"),
            Pixel("cy"),
            Zero,
            Zero,
            Zero,
            Zero,
        ],
        written: false,
    },
    Colmap {
        name: "FISHEYE",
        params: &["fx", "fy", "cx", "cy"],
        ours: &[
            Value("fx"),
            Value("fy"),
            Pixel("cx"),
            Pixel("cy"),
            Zero,
            Zero,
            Zero,
            Zero,
        ],
        written: false,
    },
];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, k1, k2, k3, k4] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        Ok(Self::new(fx, fy, cx, cy, [k1, k2, k3, k4]))
    }

    fn params(&self) -> Vec<f64> {
        let mut params = vec![self.fx, self.fy, self.cx, self.cy];
        params.extend(self.k);
        params
    }
}

impl CameraModel for Fisheye {
    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(point).map(|(p, _)| p)
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (x, y, z) = (point.x, point.y, point.z);
        if !point.iter().all(|v| v.is_finite()) {
            return None;
        }
        let rho2 = x * x + y * y;
        let rho = rho2.sqrt();
        let w2 = rho2 + z * z;
        if w2 == 0.0 || !w2.is_finite() {
            return None;
        }
        let theta = rho.atan2(z);
        if theta >= self.theta_max || self.theta_max.is_nan() {
            return None;
        }
        let (d, dd) = self.distorted_angle(theta);
        // m = g (x, y) with g = θ_d/ρ; h = (∂g/∂ρ)/ρ; gz = ∂g/∂z.
        let gz = -dd / w2;
        let (g, h) = if z > 0.0 && rho <= 1e-9 * z {
            // θ ≈ ρ/z - (ρ/z)³/3: g ≈ (1 + (k1 - 1/3) s²)/z with s = ρ/z.
            let c = self.k[0] - 1.0 / 3.0;
            let s2 = rho2 / (z * z);
            ((1.0 + c * s2) / z, 2.0 * c / (z * z * z))
        } else {
            let g = d / rho;
            (g, (dd * z / w2 - g) / rho2)
        };
        let m = Vector2::new(g * x, g * y);
        let jm = Matrix2x3::new(
            g + h * x * x,
            h * x * y,
            gz * x,
            h * x * y,
            g + h * y * y,
            gz * y,
        );
        let k = self.pinhole();
        let pixel = k.pixel_from_normalized(&m);
        let jacobian = k.normalized_jacobian() * jm;
        if pixel.iter().chain(jacobian.iter()).all(|v| v.is_finite()) {
            Some((pixel, jacobian))
        } else {
            None
        }
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        let m = self.pinhole().normalized_from_pixel(pixel);
        let theta_d = m.norm();
        if theta_d == 0.0 {
            return Ok(Vector3::new(0.0, 0.0, 1.0));
        }
        let theta = self.undistort_angle(theta_d)?;
        let (s, c) = theta.sin_cos();
        Ok(Vector3::new(s * m.x / theta_d, s * m.y / theta_d, c))
    }
}

impl UnprojectAll for Fisheye {
    /// Nothing: the monotone range θ_max is computed when the model is made.
    type Prepared = ();

    fn prepare(&self) {}

    /// Eight pixels a step ([`Fisheye::undistort_angle_lanes`]); the per-point solver takes the pixels that do not
    /// settle (and the principal point).
    fn unproject_all(
        &self,
        _: &(),
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if !self.is_valid() {
            return with_fallback(self, pixels, none_settled(pixels.len()));
        }
        let (fx, fy) = (f64x8::splat(self.fx), f64x8::splat(self.fy));
        let (cx, cy) = (f64x8::splat(self.cx), f64x8::splat(self.cy));
        let mut bearings = Vec::with_capacity(pixels.len());
        let mut unsettled = Vec::new();
        for (c, chunk) in pixels.chunks(8).enumerate() {
            let (u, v) = lanes::load8(chunk);
            let (mx, my) = ((u - cx) / fx, (v - cy) / fy);
            let theta_d = (mx * mx + my * my).sqrt();
            let (theta, settled) = self.undistort_angle_lanes(theta_d);
            let (sin, cos) = theta.sin_cos();
            let scale = sin / theta_d;
            let at = (8 * c, chunk.len());
            lanes::push((mx * scale, my * scale, cos), settled, at, &mut bearings, &mut unsettled);
        }
        with_fallback(self, pixels, (bearings, unsettled))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_opencv_formula_for_z_positive() {
        let k = [0.05, -0.01, 0.002, -0.0005];
        let cam = Fisheye::new(400.0, 410.0, 640.0, 512.0, k);
        let p = Vector3::new(0.7, -0.4, 1.3);
        let (a, b): (f64, f64) = (p.x / p.z, p.y / p.z);
        let r = (a * a + b * b).sqrt();
        let t = r.atan();
        let td =
            t * (1.0 + k[0] * t.powi(2) + k[1] * t.powi(4) + k[2] * t.powi(6) + k[3] * t.powi(8));
        let expected = Vector2::new(400.0 * td / r * a + 640.0, 410.0 * td / r * b + 512.0);
        assert!((cam.project(&p).unwrap() - expected).norm() < 1e-10);
    }

    #[test]
    fn monotone_range() {
        assert_eq!(Fisheye::new(1.0, 1.0, 0.0, 0.0, [0.0; 4]).max_angle(), PI);
        let cam = Fisheye::new(1.0, 1.0, 0.0, 0.0, [0.05, -0.01, 0.002, -0.0005]);
        let t = cam.max_angle();
        assert!(t > 2.0 && t < 2.2, "{t}");
        assert!(cam.distorted_angle(t).1.abs() < 1e-9);
        // 110 degrees from the axis (behind the image plane) is imaged, 135 degrees is beyond θ_max.
        let behind = Vector3::new(1.0, 0.0, -(20f64.to_radians().tan()));
        let pixel = cam.project(&behind).unwrap();
        assert!((cam.unproject(&pixel).unwrap() - behind.normalize()).norm() < 1e-12);
        assert!(cam.project(&Vector3::new(1.0, 0.0, -1.0)).is_none());
        // Beyond the largest θ_d there is no preimage.
        let beyond = Vector2::new(cam.distorted_angle(t).0 + 0.01, 0.0);
        assert_eq!(cam.unproject(&beyond), Err(UnprojectError::NoConvergence));
    }

    #[test]
    fn on_axis_limit() {
        let cam = Fisheye::new(300.0, 300.0, 10.0, 20.0, [0.1, 0.0, 0.0, 0.0]);
        let (p, j) = cam
            .project_with_jacobian(&Vector3::new(0.0, 0.0, 2.0))
            .unwrap();
        assert_eq!(p, Vector2::new(10.0, 20.0));
        assert!((j[(0, 0)] - 150.0).abs() < 1e-9 && (j[(1, 1)] - 150.0).abs() < 1e-9);
        assert_eq!(
            cam.unproject(&Vector2::new(10.0, 20.0)).unwrap(),
            Vector3::new(0.0, 0.0, 1.0)
        );
        assert!(cam.project(&Vector3::zeros()).is_none());
        assert!(cam.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    }
}
