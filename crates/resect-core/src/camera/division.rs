//! The one-parameter division model of A. W. Fitzgibbon, "Simultaneous linear estimation of multiple view
//! geometry and lens distortion", CVPR 2001, as COLMAP's DIVISION and SIMPLE_DIVISION and PoseLib's DIVISION
//! models: a pixel's ray is `(x, y, 1 + k (x² + y²))` in its normalized coordinates, so unprojection is closed
//! form and projection solves a quadratic.
//!
//! ```text
//! (x, y) = ((u - cx)/fx, (v - cy)/fy),  bearing ∝ (x, y, 1 + k (x² + y²))
//! a point P = (X, Y, Z), ρ = |(X, Y)|: (x, y) = 2 (X, Y) / (Z + sqrt(Z² - 4 k ρ²))
//! ```
//! For k > 0 the image of the model ends at the fold `k (x² + y²) = 1` (the ray turns back there): points
//! beyond it have no pixel and pixels beyond it no bearing. For k < 0 the model images directions beyond 90 deg
//! from the axis (Z <= 0), as COLMAP's and PoseLib's formula does.

use super::pinhole::Pinhole;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{checked_bearing, none_settled, with_fallback, CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2x3, RowVector3, Vector2, Vector3};

/// A division-model camera: intrinsics (px) and the distortion k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Division {
    /// Focal lengths and principal point (px).
    pub pinhole: Pinhole,
    /// The division coefficient k.
    pub k: f64,
}

impl Division {
    /// Whether every parameter is finite and the focal lengths positive.
    pub fn is_valid(&self) -> bool {
        self.pinhole.is_valid() && self.k.is_finite()
    }
}

impl ModelSpec for Division {
    const NAME: &'static str = "division";
    const PARAMS: &'static [&'static str] = &["fx", "fy", "cx", "cy", "k"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[610.0, 611.0, 319.5, 239.5, -0.18];
    const COLMAP: &'static [Colmap] = &[
        Colmap {
            name: "SIMPLE_DIVISION",
            params: &["f", "cx", "cy", "k"],
            ours: &[Value("f"), Value("f"), Pixel("cx"), Pixel("cy"), Value("k")],
            written: false,
        },
        Colmap {
            name: "DIVISION",
            params: &["fx", "fy", "cx", "cy", "k"],
            ours: &[
                Value("fx"),
                Value("fy"),
                Pixel("cx"),
                Pixel("cy"),
                Value("k"),
            ],
            written: true,
        },
    ];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, k] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        Ok(Self {
            pinhole: Pinhole::new(fx, fy, cx, cy),
            k,
        })
    }

    fn params(&self) -> Vec<f64> {
        let p = self.pinhole;
        vec![p.fx, p.fy, p.cx, p.cy, self.k]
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
        if !point.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Scaled to a unit vector first: the model is homogeneous and the squares must not overflow.
        let scale = point.amax();
        if scale == 0.0 {
            return None;
        }
        let p = point / scale;
        let (x, y, z) = (p.x, p.y, p.z);
        let rho2 = x * x + y * y;
        let disc2 = z * z - 4.0 * self.k * rho2;
        if disc2 < 0.0 {
            return None;
        }
        let disc = disc2.sqrt();
        let den = z + disc;
        // the fold (disc = 0, k > 0) and beyond have no pixel; den <= 0 is behind a lens of k >= 0
        if den <= 0.0 || disc == 0.0 {
            return None;
        }
        let r = 2.0 / den;
        let m = Vector2::new(r * x, r * y);
        // dr/dp = -2/den² (d disc/dp + e_z), d disc/dp = (-4k x, -4k y, z)/disc; then m = r (x, y)
        let dr = RowVector3::new(-4.0 * self.k * x, -4.0 * self.k * y, z) / disc
            + RowVector3::new(0.0, 0.0, 1.0);
        let dr = dr * (-2.0 / (den * den));
        let mut jm = Matrix2x3::from_rows(&[dr * x, dr * y]);
        jm[(0, 0)] += r;
        jm[(1, 1)] += r;
        let k = self.pinhole;
        let pixel = k.pixel_from_normalized(&m);
        let jacobian = k.normalized_jacobian() * jm / scale;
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
        let n = self.pinhole.normalized_from_pixel(pixel);
        let s = n.x.abs().max(n.y.abs()).max(1.0);
        let (x, y) = (n.x / s, n.y / s);
        // k r² with r² = s² (x² + y²), kept finite by the scaling
        let kr2 = self.k * s * (s * (x * x + y * y));
        if kr2 >= 1.0 || !kr2.is_finite() {
            return Err(UnprojectError::NoConvergence);
        }
        let bearing = Vector3::new(x, y, (1.0 + kr2) / s);
        Ok(bearing.normalize())
    }
}

impl UnprojectAll for Division {
    /// Nothing.
    type Prepared = ();

    fn prepare(&self) {}

    /// Every pixel through the closed-form inverse; pixels at or past the fold and any value out of range
    /// through [`CameraModel::unproject`].
    fn unproject_all(
        &self,
        _: &(),
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if !self.is_valid() {
            return with_fallback(self, pixels, none_settled(pixels.len()));
        }
        let mut bearings = Vec::with_capacity(pixels.len());
        let mut unsettled = Vec::new();
        for (i, pixel) in pixels.iter().enumerate() {
            let n = self.pinhole.normalized_from_pixel(pixel);
            let r2 = n.x * n.x + n.y * n.y;
            let z = 1.0 + self.k * r2;
            // (x, y, 1 + k r²) normalized, short of the fold and of any overflow (else the per-point path)
            let bearing = Vector3::new(n.x, n.y, z) / (r2 + z * z).sqrt();
            if r2 < 1e100 && self.k * r2 < 1.0 && checked_bearing(bearing).is_ok() {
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
    use crate::camera::checked_unproject;

    #[test]
    fn the_batch_gives_the_per_point_answer_where_the_squares_overflow() {
        // k r² near -1e249 off the centre: (x, y, 1 + k r²) has an infinite norm unscaled
        let cam = Division::from_params(&[600.0, 610.0, 320.0, 240.0, -1e250]).unwrap();
        for pixel in [Vector2::new(500.0, 100.0), Vector2::new(320.0, 240.0)] {
            let batch = cam.unproject_all(&(), &[pixel]);
            let single = checked_unproject(&cam, &pixel).map(|b| vec![b]).map_err(|e| (0, e));
            assert_eq!(batch, single, "{pixel}");
        }
    }

    #[test]
    fn the_ray_of_a_pixel_is_x_y_one_plus_k_r2() {
        let cam = Division::from_params(&[600.0, 610.0, 320.0, 240.0, -0.2]).unwrap();
        let pixel = Vector2::new(500.0, 100.0);
        let (x, y) = ((500.0 - 320.0) / 600.0, (100.0 - 240.0) / 610.0);
        let expected = Vector3::new(x, y, 1.0 - 0.2 * (x * x + y * y)).normalize();
        let bearing = cam.unproject(&pixel).unwrap();
        assert!((bearing - expected).norm() < 1e-15);
        assert!((cam.project(&(bearing * 3.0)).unwrap() - pixel).norm() < 1e-10);
        // k < 0 images directions behind the image plane
        let behind = Vector3::new(1.0, 0.5, -0.2);
        let back = cam.unproject(&cam.project(&behind).unwrap()).unwrap();
        assert!((back - behind.normalize()).norm() < 1e-13);
        // k > 0: the fold at k r² = 1
        let folded = Division::from_params(&[600.0, 600.0, 320.0, 240.0, 0.25]).unwrap();
        assert_eq!(
            folded.unproject(&Vector2::new(320.0 + 600.0 * 2.5, 240.0)),
            Err(UnprojectError::NoConvergence)
        );
        assert!(folded.project(&Vector3::new(1.0, 0.0, -0.1)).is_none());
    }
}
