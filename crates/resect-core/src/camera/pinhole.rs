//! The pinhole camera: `u = fx x/z + skew y/z + cx`, `v = fy y/z + cy`.

use super::lanes;
use super::registry::{wrong_count, Colmap, ModelSpec, Positive, Source::*};
use super::{checked_unproject, CameraModel, UnprojectAll, UnprojectError};

use nalgebra::{Matrix2x3, Matrix3, Vector2, Vector3};
use wide::f64x4;

/// Pinhole intrinsics in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length along x (px).
    pub fx: f64,
    /// Focal length along y (px).
    pub fy: f64,
    /// Principal point x (px).
    pub cx: f64,
    /// Principal point y (px).
    pub cy: f64,
    /// Skew (px).
    pub skew: f64,
}

impl Pinhole {
    /// A pinhole camera without skew.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Self {
        Self {
            fx,
            fy,
            cx,
            cy,
            skew: 0.0,
        }
    }

    /// The calibration matrix K.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0,
        )
    }

    /// Normalized image coordinates (x/z, y/z) -> pixel.
    pub fn pixel_from_normalized(&self, n: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(
            self.fx * n.x + self.skew * n.y + self.cx,
            self.fy * n.y + self.cy,
        )
    }

    /// Pixel -> normalized image coordinates (x/z, y/z).
    pub fn normalized_from_pixel(&self, p: &Vector2<f64>) -> Vector2<f64> {
        let y = (p.y - self.cy) / self.fy;
        Vector2::new((p.x - self.cx - self.skew * y) / self.fx, y)
    }

    /// Jacobian of the pixel with respect to the normalized coordinates.
    pub fn normalized_jacobian(&self) -> nalgebra::Matrix2<f64> {
        nalgebra::Matrix2::new(self.fx, self.skew, 0.0, self.fy)
    }

    /// Whether the parameters are finite with non-zero focal lengths.
    pub fn is_valid(&self) -> bool {
        [self.fx, self.fy, self.cx, self.cy, self.skew]
            .iter()
            .all(|v| v.is_finite())
            && self.fx > 0.0
            && self.fy > 0.0
    }
}

/// Normalized coordinates of a camera-frame point and their Jacobian (2 x 3); `None` behind the camera or for a
/// point that is not finite.
pub fn normalize_with_jacobian(p: &Vector3<f64>) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
    if p.z.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
        || !p.iter().all(|v| v.is_finite())
    {
        return None;
    }
    let iz = 1.0 / p.z;
    let n = Vector2::new(p.x * iz, p.y * iz);
    let j = Matrix2x3::new(iz, 0.0, -n.x * iz, 0.0, iz, -n.y * iz);
    Some((n, j))
}

/// The unit bearing of normalized coordinates.
pub fn bearing_from_normalized(n: &Vector2<f64>) -> Vector3<f64> {
    // Scaled first so that (x, y, 1) of a pixel far outside the image does not overflow in the norm.
    let s = n.x.abs().max(n.y.abs()).max(1.0);
    Vector3::new(n.x / s, n.y / s, 1.0 / s).normalize()
}

impl ModelSpec for Pinhole {
    const NAME: &'static str = "pinhole";
    const PARAMS: &'static [&'static str] = &["fx", "fy", "cx", "cy", "skew"];
    const POSITIVE: &'static [(&'static str, Positive)] = &[
        ("fx", Positive::FocalLength),
        ("fy", Positive::FocalLength),
    ];
    const EXAMPLE: &'static [f64] = &[800.0, 790.0, 319.5, 239.5, 0.0];
    const COLMAP: &'static [Colmap] = &[
        Colmap {
            name: "SIMPLE_PINHOLE",
            params: &["f", "cx", "cy"],
            ours: &[Value("f"), Value("f"), Pixel("cx"), Pixel("cy"), Zero],
            written: false,
        },
        Colmap {
            name: "PINHOLE",
            params: &["fx", "fy", "cx", "cy"],
            ours: &[Value("fx"), Value("fy"), Pixel("cx"), Pixel("cy"), Zero],
            written: true,
        },
    ];

    fn from_params(params: &[f64]) -> crate::error::Result<Self> {
        let &[fx, fy, cx, cy, skew] = params else {
            return Err(wrong_count(Self::NAME, Self::PARAMS, params.len()));
        };
        Ok(Self {
            fx,
            fy,
            cx,
            cy,
            skew,
        })
    }

    fn params(&self) -> Vec<f64> {
        vec![self.fx, self.fy, self.cx, self.cy, self.skew]
    }
}

impl CameraModel for Pinhole {
    fn as_pinhole(&self) -> Option<Pinhole> {
        Some(*self)
    }

    fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        normalize_with_jacobian(point).map(|(n, _)| self.pixel_from_normalized(&n))
    }

    fn project_with_jacobian(
        &self,
        point: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let (n, jn) = normalize_with_jacobian(point)?;
        Some((
            self.pixel_from_normalized(&n),
            self.normalized_jacobian() * jn,
        ))
    }

    fn unproject(&self, pixel: &Vector2<f64>) -> Result<Vector3<f64>, UnprojectError> {
        if !pixel.iter().all(|v| v.is_finite()) || !self.is_valid() {
            return Err(UnprojectError::NotFinite);
        }
        Ok(bearing_from_normalized(&self.normalized_from_pixel(pixel)))
    }
}

impl UnprojectAll for Pinhole {
    type Prepared = ();

    fn prepare(&self) {}

    /// Four pixels a step (one square root and one division serve four); when one of them has no finite bearing
    /// (or the camera is not valid), every pixel by [`checked_unproject`].
    fn unproject_all(
        &self,
        _: &(),
        pixels: &[Vector2<f64>],
    ) -> Result<Vec<Vector3<f64>>, (usize, UnprojectError)> {
        if let Some(fast) = self.is_valid().then(|| bearings(self, pixels)).flatten() {
            return Ok(fast);
        }
        pixels
            .iter()
            .enumerate()
            .map(|(i, p)| checked_unproject(self, p).map_err(|e| (i, e)))
            .collect()
    }
}

/// The unit bearings of a valid pinhole's pixels, four a step; `None` when one of them is not finite (a pixel so
/// far out that the sum of squares overflows).
fn bearings(pin: &Pinhole, pixels: &[Vector2<f64>]) -> Option<Vec<Vector3<f64>>> {
    let (per_fx, per_fy) = (f64x4::splat(1.0 / pin.fx), f64x4::splat(1.0 / pin.fy));
    let (cx, cy, skew) = (
        f64x4::splat(pin.cx),
        f64x4::splat(pin.cy),
        f64x4::splat(pin.skew),
    );
    let mut out = Vec::with_capacity(pixels.len());
    let mut finite = f64x4::splat(f64::from_bits(u64::MAX));
    for chunk in pixels.chunks(4) {
        // the extra lanes of a short last step are not kept
        let (u, v) = lanes::load4(chunk);
        let y = (v - cy) * per_fy;
        let x = (u - cx - skew * y) * per_fx;
        let s = f64x4::ONE / (x * x + y * y + f64x4::ONE).sqrt();
        let (bx, by) = (x * s, y * s);
        finite &= bx.is_finite() & by.is_finite() & s.is_finite() & s.simd_gt(f64x4::ZERO);
        let (bx, by, bz) = (bx.to_array(), by.to_array(), s.to_array());
        out.extend((0..chunk.len()).map(|k| Vector3::new(bx[k], by[k], bz[k])));
    }
    finite.all().then_some(out)
}
