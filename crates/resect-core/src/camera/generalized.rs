//! Generalized (non-central) observations: rays with an origin and a unit direction in the device frame
//! (Chen & Chang 2004, "On pose recovery for generalized visual sensors", IEEE TPAMI 26(7), Section 2).

use crate::error::{Error, Result};
use nalgebra::Vector3;

/// Rays of a generalized imaging device: ray `i` is `origins[i] + s directions[i]`, `s > 0`, directions unit.
#[derive(Debug, Clone, PartialEq)]
pub struct Rays {
    /// Ray origins (device frame).
    pub origins: Vec<Vector3<f64>>,
    /// Unit ray directions (device frame).
    pub directions: Vec<Vector3<f64>>,
}

impl Rays {
    /// Validated rays: equal counts, finite values, non-zero directions (normalized here).
    pub fn new(origins: Vec<Vector3<f64>>, directions: Vec<Vector3<f64>>) -> Result<Self> {
        if origins.len() != directions.len() {
            return Err(Error::InvalidInput(format!(
                "rays have {} origins but {} directions; give one origin per direction",
                origins.len(),
                directions.len()
            )));
        }
        if let Some(i) = origins
            .iter()
            .position(|o| !o.iter().all(|v| v.is_finite()))
        {
            return Err(Error::InvalidInput(format!(
                "ray origin {i} is not finite (NaN or inf)"
            )));
        }
        let mut unit = Vec::with_capacity(directions.len());
        for (i, d) in directions.iter().enumerate() {
            if !d.iter().all(|v| v.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "ray direction {i} is not finite (NaN or inf)"
                )));
            }
            let Some(u) = crate::geometry::unit_direction(d) else {
                return Err(Error::InvalidInput(format!(
                    "ray direction {i} is zero; every ray needs a direction"
                )));
            };
            unit.push(u);
        }
        Ok(Self {
            origins,
            directions: unit,
        })
    }

    /// An error unless there are as many origins as directions and `n` rays, one per object point (the fields
    /// are public, so a `Rays` built by hand may be inconsistent).
    pub fn check_count(&self, n: usize) -> Result<()> {
        if self.origins.len() != self.directions.len() {
            return Err(Error::InvalidInput(format!(
                "rays have {} origins but {} directions; give one origin per direction",
                self.origins.len(),
                self.directions.len()
            )));
        }
        if self.len() != n {
            return Err(Error::LengthMismatch {
                argument: "rays",
                actual: self.len(),
                reference: "object_points",
                expected: n,
            });
        }
        Ok(())
    }

    /// Number of rays.
    pub fn len(&self) -> usize {
        self.origins.len()
    }

    /// Whether there are no rays.
    pub fn is_empty(&self) -> bool {
        self.origins.is_empty()
    }

    /// The point of ray `i` closest to `p` (its parameter clamped to s >= 0).
    pub fn closest_point(&self, i: usize, p: &Vector3<f64>) -> Vector3<f64> {
        let s = (p - self.origins[i]).dot(&self.directions[i]).max(0.0);
        self.origins[i] + self.directions[i] * s
    }

    /// Distance of `p` (device frame) from ray `i`, the point-to-ray residual of Chen & Chang's eq. (18).
    pub fn distance(&self, i: usize, p: &Vector3<f64>) -> f64 {
        (p - self.closest_point(i, p)).norm()
    }
}
