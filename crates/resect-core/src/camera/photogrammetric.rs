//! The metric (photogrammetric) camera of the crane paper: Wang & Zhao 2019, IEEE Access 7, Tables 1-2, whose
//! calibration follows J. Heikkilae, "Geometric camera calibration using circular control points", IEEE TPAMI
//! 22(10), 2000, eq. (3)-(4), with the radial and decentering terms of D. C. Brown, "Decentering distortion of
//! lenses", Photogrammetric Engineering 32(3), 1966, and a thin prism term.
//!
//! Parameters: focal length f (mm), pixel size (mm; x and y may differ), image width and height (px),
//! principal point offset dx, dy (mm, from the image centre), radial k1 k2, decentering q1 q2, thin prism s1 s2.
//!
//! Frames. The photogrammetric image frame has its origin at the image centre, x right and y UP, in mm. A point
//! of our camera frame (x right, y down, z forward) has the photogrammetric normalized coordinates
//! `x_n = X/Z, y_n = -Y/Z`.
//!
//! Decision: the distortion coefficients act on the dimensionless normalized coordinates `(x_n, y_n)` (not on
//! mm), as the Bouguet / Heikkilae calibration toolbox does; Table 2's `k1 = -0.1259, k2 = -0.1309` only make
//! sense that way (on mm they would fold the image a few mm from the centre). With `r² = x_n² + y_n²`:
//! ```text
//! δx = x_n (k1 r² + k2 r⁴) + 2 q1 x_n y_n + q2 (r² + 2 x_n²) + s1 r²
//! δy = y_n (k1 r² + k2 r⁴) + q1 (r² + 2 y_n²) + 2 q2 x_n y_n + s2 r²
//! x_img = f (x_n + δx) + dx,   y_img = f (y_n + δy) + dy                       (mm, y up)
//! u = (width - 1)/2 + x_img / pixel_x,   v = (height - 1)/2 - y_img / pixel_y  (px, OpenCV's pixel origin)
//! ```
//! The distortion is the [`BrownDistortion`] with `p1 = q1, p2 = q2, s1 = s1, s3 = s2` applied to `(x_n, y_n)`.

use super::distortion::BrownDistortion;
use super::pinhole::{normalize_with_jacobian, Pinhole};
use super::registry::{wrong_count, ModelSpec, Positive};
use super::{none_settled, with_fallback, CameraModel, ImageSize, UnprojectAll, UnprojectError};
use crate::error::Error;
use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// A metric camera with Heikkilae / Brown distortion on photogrammetric normalized coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Photogrammetric {
    /// Focal length (mm).
    pub focal_mm: f64,
    /// Pixel width (mm).
    pub pixel_x_mm: f64,
    /// Pixel height (mm).
    pub pixel_y_mm: f64,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Principal point offset from the image centre along the image x axis (mm, right).
    pub dx_mm: f64,
    /// Principal point offset from the image centre along the image y axis (mm, UP).
    pub dy_mm: f64,
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// Decentering coefficient q1.
    pub q1: f64,
    /// Decentering coefficient q2.
    pub q2: f64,
    /// Thin prism coefficient on x.
    pub s1: f64,
    /// Thin prism coefficient on y.
    pub s2: f64,
}

impl Photogrammetric {
    /// A distortion-free metric camera with square pixels and the principal point at the image centre.
    pub fn new(focal_mm: f64, pixel_mm: f64, width: u32, height: u32) -> Self {
        Self {
            focal_mm,
            pixel_x_mm: pixel_mm,
            pixel_y_mm: pixel_mm,
            width,
            height,
            dx_mm: 0.0,
            dy_mm: 0.0,
            k1: 0.0,
            k2: 0.0,
            q1: 0.0,
            q2: 0.0,
            s1: 0.0,
            s2: 0.0,
        }
    }

    /// The camera of the crane paper (Wang & Zhao 2019, Table 2): 8688 x 5792 px of 4.14 µm, f = 57.516 mm,
    /// principal point offset (0.2898, -1.7181) mm, k1 = -0.1259, k2 = -0.1309, no other distortion.
    pub fn crane_paper() -> Self {
        Self::new(57.516, 0.00414, 8688, 5792)
            .with_principal_point(0.2898, -1.7181)
            .with_radial(-0.1259, -0.1309)
    }

    /// With separate pixel width and height (mm).
    pub fn with_pixel_size(mut self, pixel_x_mm: f64, pixel_y_mm: f64) -> Self {
        self.pixel_x_mm = pixel_x_mm;
        self.pixel_y_mm = pixel_y_mm;
        self
    }

    /// With the principal point offset (mm, x right, y up, from the image centre).
    pub fn with_principal_point(mut self, dx_mm: f64, dy_mm: f64) -> Self {
        self.dx_mm = dx_mm;
        self.dy_mm = dy_mm;
        self
    }

    /// With the radial coefficients k1, k2.
    pub fn with_radial(mut self, k1: f64, k2: f64) -> Self {
        self.k1 = k1;
        self.k2 = k2;
        self
    }

    /// With the decentering coefficients q1, q2.
    pub fn with_decentering(mut self, q1: f64, q2: f64) -> Self {
        self.q1 = q1;
        self.q2 = q2;
        self
    }

    /// With the thin prism coefficients s1, s2.
    pub fn with_thin_prism(mut self, s1: f64, s2: f64) -> Self {
        self.s1 = s1;
        self.s2 = s2;
        self
    }

    /// The distortion on photogrammetric normalized coordinates.
    pub fn distortion(&self) -> BrownDistortion {
        BrownDistortion {
            k1: self.k1,
            k2: self.k2,
            p1: self.q1,
            p2: self.q2,
            s1: self.s1,
            s3: self.s2,
            ..Default::default()
        }
    }

    /// Whether every parameter is finite, f is non-zero, the pixel sizes are positive and the image is not empty.
    pub fn is_valid(&self) -> bool {
        let values = [
            self.focal_mm,
            self.pixel_x_mm,
            self.pixel_y_mm,
            self.dx_mm,
            self.dy_mm,
            self.k1,
            self.k2,
            self.q1,
            self.q2,
            self.s1,
            self.s2,
        ];
        values.iter().all(|v| v.is_finite())
            && self.focal_mm > 0.0
            && self.pixel_x_mm > 0.0
            && self.pixel_y_mm > 0.0
            && self.width > 0
            && self.height > 0
    }

    /// The pixel of the image centre, ((width - 1)/2, (height - 1)/2).
    pub fn image_centre_pixel(&self) -> Vector2<f64> {
        Vector2::new(
            (f64::from(self.width) - 1.0) * 0.5,
            (f64::from(self.height) - 1.0) * 0.5,
        )
    }

    /// Photogrammetric image coordinates (mm from the image centre, x right, y up) of a pixel.
    pub fn image_mm_from_pixel(&self, pixel: &Vector2<f64>) -> Vector2<f64> {
        let c = self.image_centre_pixel();
        Vector2::new(
            (pixel.x - c.x) * self.pixel_x_mm,
            (c.y - pixel.y) * self.pixel_y_mm,
        )
    }

    /// The pixel of photogrammetric image coordinates (mm from the image centre, x right, y up).
    pub fn pixel_from_image_mm(&self, image_mm: &Vector2<f64>) -> Vector2<f64> {
        let c = self.image_centre_pixel();
        Vector2::new(
            c.x + image_mm.x / self.pixel_x_mm,
            c.y - image_mm.y / self.pixel_y_mm,
        )
    }

    /// Image coordinates (mm, y up) of undistorted photogrammetric normalized coordinates (x_n, y_n), and the
    /// Jacobian of the image coordinates with respect to them.
    pub fn image_mm_from_normalized(
        &self,
        n: &Vector2<f64>,
    ) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let (d, j) = self.distortion().distort_with_jacobian(n)?;
        let f = self.focal_mm;
        Some((
            Vector2::new(f * d.x + self.dx_mm, f * d.y + self.dy_mm),
            j * f,
        ))
    }

    /// Undistorted photogrammetric normalized coordinates (x_n, y_n) of image coordinates (mm, y up).
    pub fn normalized_from_image_mm(
        &self,
        image_mm: &Vector2<f64>,
    ) -> Result<Vector2<f64>, UnprojectError> {
        if !image_mm.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        self.distortion()
            .undistort(&self.distorted_from_image_mm(image_mm))
    }

    /// Distorted photogrammetric normalized coordinates of image coordinates (mm, y up).
    fn distorted_from_image_mm(&self, image_mm: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            (image_mm.x - self.dx_mm) / self.focal_mm,
            (image_mm.y - self.dy_mm) / self.focal_mm,
        )
    }

    /// Image coordinates (mm from the image centre, x right, y up) of a point of our camera frame.
    pub fn project_image_mm(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        let (n, _) = normalize_with_jacobian(point)?;
        self.image_mm_from_normalized(&Vector2::new(n.x, -n.y))
            .map(|(m, _)| m)
    }

    /// The unit bearing in our camera frame (x right, y down, z forward) of image coordinates (mm, y up).
    pub fn unproject_image_mm(
        &self,
        image_mm: &Vector2<f64>,
    ) -> Result<Vector3<f64>, UnprojectError> {
        let n = self.normalized_from_image_mm(image_mm)?;
        Ok(Vector3::new(n.x, -n.y, 1.0).normalize())
    }
}

/// An image size in pixels given as a parameter: a whole number in `0..=u32::MAX` (0 is refused by the image
/// size check).
fn pixels(param: &str, value: f64) -> crate::error::Result<u32> {
    if value.fract() == 0.0 && (0.0..=f64::from(u32::MAX)).contains(&value) {
        Ok(value as u32)
    } else {
        Err(Error::InvalidInput(format!(
            "camera parameter {param} of the photogrammetric model is {value}; it must be a whole number of \
             pixels"
        )))
    }
}

impl ModelSpec for Photogrammetric {
    const NAME: &'static str = "photogrammetric";
    const PARAMS: &'static [&'static str] = &[
        "focal_mm",
        "pixel_x_mm",
        "pixel_y_mm",
        "width",
        "height",
        "dx_mm",
        "dy_mm",
        "k1",
        "k2",
        "q1",
        "q2",
        "s1",
        "s2",
    ];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("focal_mm", Positive::FocalLength),
        ("pixel_x_mm", Positive::PixelSizeMm),
        ("pixel_y_mm", Positive::PixelSizeMm),
    ];
    /// The crane paper's camera ([`Photogrammetric::crane_paper`]).
    const EXAMPLE: &'static [f64] = &[
        57.516, 0.00414, 0.00414, 8688.0, 5792.0, 0.2898, -1.7181, -0.1259, -0.1309, 0.0, 0.0, 0.0, 0.0,
    ];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[focal_mm, pixel_x_mm, pixel_y_mm, width, height, dx_mm, dy_mm, k1, k2, q1, q2, s1, s2] =
            params
        else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        Ok(Self {
            focal_mm,
            pixel_x_mm,
            pixel_y_mm,
            width: pixels("width", width)?,
            height: pixels("height", height)?,
            dx_mm,
            dy_mm,
            k1,
            k2,
            q1,
            q2,
            s1,
            s2,
        })
    }

    fn params(&self) -> Vec<f64> {
        vec![
            self.focal_mm,
            self.pixel_x_mm,
            self.pixel_y_mm,
            f64::from(self.width),
            f64::from(self.height),
            self.dx_mm,
            self.dy_mm,
            self.k1,
            self.k2,
            self.q1,
            self.q2,
            self.s1,
            self.s2,
        ]
    }

    fn own_image_size(&self) -> Option<ImageSize> {
        Some(ImageSize {
            width: self.width,
            height: self.height,
        })
    }
}

impl CameraModel for Photogrammetric {
    /// Without distortion the model is a pinhole: `fx = f / pixel_x`, `fy = f / pixel_y`, the principal point
    /// offset by `(dx / pixel_x, -dy / pixel_y)` from the image centre.
    fn as_pinhole(&self) -> Option<Pinhole> {
        let centre = self.image_centre_pixel();
        self.distortion().is_zero().then(|| {
            Pinhole::new(
                self.focal_mm / self.pixel_x_mm,
                self.focal_mm / self.pixel_y_mm,
                centre.x + self.dx_mm / self.pixel_x_mm,
                centre.y - self.dy_mm / self.pixel_y_mm,
            )
        })
    }

    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_image_mm(point)
            .map(|m| self.pixel_from_image_mm(&m))
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (n, jn) = normalize_with_jacobian(point)?;
        let (m, jm) = self.image_mm_from_normalized(&Vector2::new(n.x, -n.y))?;
        let flip = Matrix2::new(1.0, 0.0, 0.0, -1.0);
        let to_pixel = Matrix2::new(1.0 / self.pixel_x_mm, 0.0, 0.0, -1.0 / self.pixel_y_mm);
        Some((self.pixel_from_image_mm(&m), to_pixel * jm * flip * jn))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) {
            return Err(UnprojectError::NotFinite);
        }
        self.unproject_image_mm(&self.image_mm_from_pixel(pixel))
    }
}

impl UnprojectAll for Photogrammetric {
    /// [`BrownDistortion::invertible_radius`].
    type Prepared = f64;

    fn prepare(&self) -> f64 {
        self.distortion().invertible_radius()
    }

    /// Without distortion as the pinhole; else [`BrownDistortion::undistort_all`] with the per-point solver for
    /// the points it leaves.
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
        let distorted: Vec<Vector2<f64>> = pixels
            .iter()
            .map(|p| self.distorted_from_image_mm(&self.image_mm_from_pixel(p)))
            .collect();
        let (mut bearings, unsettled) = self.distortion().undistort_all(*radius, &distorted);
        // our camera frame has y down
        bearings.iter_mut().for_each(|b| b.y = -b.y);
        with_fallback(self, pixels, (bearings, unsettled))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formula_by_hand_and_frames() {
        let cam = Photogrammetric::new(50.0, 0.005, 6000, 4000)
            .with_pixel_size(0.005, 0.006)
            .with_principal_point(0.1, -0.2)
            .with_radial(-0.1, 0.02)
            .with_decentering(1e-4, -2e-4)
            .with_thin_prism(3e-5, -4e-5);
        // A point up and to the right of the axis: y down is negative.
        let p = Vector3::new(0.2, -0.1, 1.0);
        let (x, y) = (0.2, 0.1);
        let r2 = x * x + y * y;
        let dx = x * (-0.1 * r2 + 0.02 * r2 * r2) + 2.0 * 1e-4 * x * y - 2e-4 * (r2 + 2.0 * x * x)
            + 3e-5 * r2;
        let dy = y * (-0.1 * r2 + 0.02 * r2 * r2) + 1e-4 * (r2 + 2.0 * y * y) + 2.0 * -2e-4 * x * y
            - 4e-5 * r2;
        let mm = Vector2::new(50.0 * (x + dx) + 0.1, 50.0 * (y + dy) - 0.2);
        assert!((cam.project_image_mm(&p).unwrap() - mm).norm() < 1e-12);
        let expected = Vector2::new(2999.5 + mm.x / 0.005, 1999.5 - mm.y / 0.006);
        let pixel = cam.project(&p).unwrap();
        assert!((pixel - expected).norm() < 1e-9);
        assert!(
            pixel.x > 2999.5 && pixel.y < 1999.5,
            "up-right of centre: {pixel:?}"
        );
        assert!((cam.image_mm_from_pixel(&pixel) - mm).norm() < 1e-12);
        assert!((cam.unproject_image_mm(&mm).unwrap() - p.normalize()).norm() < 1e-12);
    }

    #[test]
    fn crane_camera_principal_point() {
        let cam = Photogrammetric::crane_paper();
        assert!(cam.is_valid());
        let pp = cam.project(&Vector3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((pp.x - (4343.5 + 0.2898 / 0.00414)).abs() < 1e-9);
        assert!((pp.y - (2895.5 + 1.7181 / 0.00414)).abs() < 1e-9);
        let mut bad = cam;
        bad.pixel_y_mm = 0.0;
        assert!(!bad.is_valid());
        assert_eq!(bad.unproject(&pp), Err(UnprojectError::NotFinite));
    }
}
