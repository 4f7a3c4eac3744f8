//! A simulated non-central catadioptric device, for tests and benchmarks of the generalized tools: a pinhole
//! camera looking at a convex spherical mirror, with exact ray tracing. A spherical mirror has no single
//! effective viewpoint (its reflected rays envelope a caustic), so the device is a nonperspective generalized
//! imaging device like the omnidirectional camera of Chen & Chang 2004, Section 6.
//!
//! Device frame: the pinhole at the origin looking along +z (x right, y down); the mirror of radius
//! `mirror_radius` centred at `(0, 0, mirror_distance)`. A pixel's camera ray hits the near side of the mirror
//! at `M`, and is reflected about the mirror's normal `n` there: the device's true ray is `(M, d - 2 (d.n) n)`.
//! The two calibration surfaces of Section 6.1 are spheres centred on the mirror's centre, of radii
//! `inner_radius < outer_radius` (both larger than the mirror): a reflected ray leaves the mirror outwards and
//! crosses each of them exactly once, at its starting and its passing point.

use super::pinhole::Pinhole;
use super::raymap::{PixelRect, RayMap};
use super::Rays;
use crate::error::{Error, Result};
use crate::limits::{check_at_most, MAX_GRID_CELLS, MAX_GRID_SIDE};
use nalgebra::{Vector2, Vector3};

type V3 = Vector3<f64>;

/// A pinhole camera looking at a convex spherical mirror, and two spherical calibration surfaces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatadioptricDevice {
    /// The camera (at the origin of the device frame, looking along +z).
    pub camera: Pinhole,
    /// Distance from the pinhole to the mirror's centre (along +z).
    pub mirror_distance: f64,
    /// Radius of the mirror.
    pub mirror_radius: f64,
    /// Radius of the inner calibration sphere (centred on the mirror's centre).
    pub inner_radius: f64,
    /// Radius of the outer calibration sphere.
    pub outer_radius: f64,
    /// The pixels the device is used (and calibrated) on.
    pub domain: PixelRect,
}

/// The default simulated device: [`catadioptric_device_with_focal`] at f = 500 px.
pub fn catadioptric_device() -> CatadioptricDevice {
    catadioptric_device_with_focal(500.0)
}

/// The simulated device with a camera of focal length `focal_px` (principal point (0, 0)): a mirror of radius 1 at
/// distance 3 (its rim at 0.354 f from the centre of the image), calibration spheres of radii 5 and 10, pixels in
/// [-f/5, f/5]^2 (camera rays up to 16 deg off axis, incidence on the mirror up to 55 deg, the corners'
/// reflected rays about 94 deg from the centre's, which points back at the camera). The geometry of the rays does
/// not depend on `f`; a larger `f` gives more pixels over the same rays (finer angular resolution).
pub fn catadioptric_device_with_focal(focal_px: f64) -> CatadioptricDevice {
    let half = focal_px / 5.0;
    CatadioptricDevice {
        camera: Pinhole::new(focal_px, focal_px, 0.0, 0.0),
        mirror_distance: 3.0,
        mirror_radius: 1.0,
        inner_radius: 5.0,
        outer_radius: 10.0,
        domain: PixelRect {
            u_min: -half,
            u_max: half,
            v_min: -half,
            v_max: half,
        },
    }
}

/// Where the ray `o + s d` (unit `d`) leaves the sphere of `centre` and `radius` that contains `o`.
fn exit_sphere(o: &V3, d: &V3, centre: &V3, radius: f64) -> Option<V3> {
    let w = o - centre;
    let b = w.dot(d);
    let disc = b * b - (w.norm_squared() - radius * radius);
    let s = -b + disc.max(0.0).sqrt();
    (disc >= 0.0 && s > 0.0).then(|| o + d * s)
}

impl CatadioptricDevice {
    /// The centre of the mirror (and of the calibration spheres).
    pub fn mirror_centre(&self) -> V3 {
        V3::new(0.0, 0.0, self.mirror_distance)
    }

    /// The true ray of a pixel: its origin on the mirror and its reflected unit direction; `None` when the
    /// camera ray misses the mirror.
    pub fn true_ray(&self, pixel: &Vector2<f64>) -> Option<(V3, V3)> {
        let n = self.camera.normalized_from_pixel(pixel);
        let d = V3::new(n.x, n.y, 1.0).normalize();
        let w = -self.mirror_centre();
        let b = w.dot(&d);
        let disc = b * b - (w.norm_squared() - self.mirror_radius * self.mirror_radius);
        if disc < 0.0 || !disc.is_finite() {
            return None;
        }
        let s = -b - disc.sqrt();
        if s <= 0.0 {
            return None;
        }
        let m = d * s;
        let normal = (m - self.mirror_centre()) / self.mirror_radius;
        let r = d - normal * (2.0 * d.dot(&normal));
        Some((m, r.normalize()))
    }

    /// The true rays of pixels (errors name a pixel whose camera ray misses the mirror).
    pub fn true_rays(&self, pixels: &[Vector2<f64>]) -> Result<Rays> {
        let mut origins = Vec::with_capacity(pixels.len());
        let mut directions = Vec::with_capacity(pixels.len());
        for (i, p) in pixels.iter().enumerate() {
            let (o, d) = self.true_ray(p).ok_or_else(|| {
                Error::InvalidInput(format!(
                    "pixel {i} = ({}, {}) does not see the mirror",
                    p.x, p.y
                ))
            })?;
            origins.push(o);
            directions.push(d);
        }
        Rays::new(origins, directions)
    }

    /// The calibration marks of a pixel: where its true ray crosses the inner and the outer sphere.
    pub fn marks(&self, pixel: &Vector2<f64>) -> Option<(V3, V3)> {
        let (o, d) = self.true_ray(pixel)?;
        let c = self.mirror_centre();
        Some((
            exit_sphere(&o, &d, &c, self.inner_radius)?,
            exit_sphere(&o, &d, &c, self.outer_radius)?,
        ))
    }

    /// The marks of a grid of pixels, row-major (`us.len()` columns, `vs.len()` rows): inner and outer points.
    pub fn calibration_marks(&self, us: &[f64], vs: &[f64]) -> Result<(Vec<V3>, Vec<V3>)> {
        let cells = us.len().saturating_mul(vs.len());
        check_at_most("grid cells", cells, MAX_GRID_CELLS, "<= 1000000")?;
        let mut inner = Vec::with_capacity(us.len() * vs.len());
        let mut outer = Vec::with_capacity(us.len() * vs.len());
        for &v in vs {
            for &u in us {
                let (a, b) = self.marks(&Vector2::new(u, v)).ok_or_else(|| {
                    Error::InvalidInput(format!(
                        "grid pixel ({u}, {v}) does not see the mirror; keep the grid on the mirror's image"
                    ))
                })?;
                inner.push(a);
                outer.push(b);
            }
        }
        Ok((inner, outer))
    }

    /// The ray map calibrated from `rows x cols` marks spread evenly over the device's domain.
    pub fn ray_map(&self, rows: usize, cols: usize) -> Result<RayMap> {
        check_at_most("rows", rows, MAX_GRID_SIDE, "<= 100000")?;
        check_at_most("cols", cols, MAX_GRID_SIDE, "<= 100000")?;
        check_at_most("rows * cols", rows * cols, MAX_GRID_CELLS, "<= 1000000")?;
        let spread = |lo: f64, hi: f64, n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n.max(2) - 1) as f64)
                .collect()
        };
        let us = spread(self.domain.u_min, self.domain.u_max, cols);
        let vs = spread(self.domain.v_min, self.domain.v_max, rows);
        let (inner, outer) = self.calibration_marks(&us, &vs)?;
        RayMap::new(us, vs, inner, outer)
    }

    /// The pixel of the domain whose true ray passes through a point of the device frame, and the distance of
    /// the point from that ray (zero up to round-off when the device sees the point).
    pub fn project(&self, point: &V3) -> Option<(Vector2<f64>, f64)> {
        let n = 24;
        let dom = self.domain;
        let candidates: Vec<Vector2<f64>> = (0..=n)
            .flat_map(|j| {
                (0..=n).map(move |i| {
                    Vector2::new(
                        dom.u_min + (dom.u_max - dom.u_min) * i as f64 / n as f64,
                        dom.v_min + (dom.v_max - dom.v_min) * j as f64 / n as f64,
                    )
                })
            })
            .collect();
        let ray = |p: &Vector2<f64>| self.true_ray(p);
        let seed = super::raymap::seed_pixel(ray, point, &candidates)?;
        super::raymap::closest_pixel(ray, point, &dom, seed)
    }
}
