//! A multi-camera rig: several central cameras fixed to one body, seen together as one generalized device
//! whose observations are rays in the rig frame (Chen & Chang 2004, IEEE TPAMI 26(7), Section 2).

use super::{Camera, Rays, UnprojectError};
use crate::error::{Error, Result};
use crate::pose::Pose;
use nalgebra::{Matrix3, Vector2};

/// Largest deviation of `R^T R` from the identity (each entry) accepted for a rotation.
const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

/// Cameras with their poses rig -> camera (`X_c = R X_rig + t`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rig {
    cameras: Vec<Camera>,
    camera_from_rig: Vec<Pose>,
}

impl Rig {
    /// A validated rig: one pose per camera, finite, each rotation orthonormal with determinant +1 within 1e-6.
    pub fn new(cameras: Vec<Camera>, camera_from_rig: Vec<Pose>) -> Result<Self> {
        if cameras.len() != camera_from_rig.len() {
            return Err(Error::InvalidInput(format!(
                "the rig has {} cameras but {} camera_from_rig poses; give one pose per camera",
                cameras.len(),
                camera_from_rig.len()
            )));
        }
        for (i, pose) in camera_from_rig.iter().enumerate() {
            let r = &pose.rotation;
            if !r
                .iter()
                .chain(pose.translation.iter())
                .all(|v| v.is_finite())
            {
                return Err(Error::InvalidInput(format!(
                    "camera_from_rig pose {i} is not finite (NaN or inf)"
                )));
            }
            let deviation = (r.transpose() * r - Matrix3::identity()).abs().max();
            if deviation > ORTHONORMAL_TOLERANCE
                || (r.determinant() - 1.0).abs() > ORTHONORMAL_TOLERANCE
            {
                return Err(Error::InvalidInput(format!(
                    "the rotation of camera_from_rig pose {i} is not a rotation (|R^T R - I| = {deviation:.3e}, \
                     det R = {:.9}); orthonormalize it (nearest_rotation)",
                    r.determinant()
                )));
            }
        }
        for (i, camera) in cameras.iter().enumerate() {
            camera
                .validate()
                .map_err(|e| Error::InvalidInput(format!("rig camera {i}: {e}")))?;
        }
        Ok(Self {
            cameras,
            camera_from_rig,
        })
    }

    /// The cameras.
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// The poses rig -> camera, one per camera.
    pub fn camera_from_rig(&self) -> &[Pose] {
        &self.camera_from_rig
    }

    /// Number of cameras.
    pub fn len(&self) -> usize {
        self.cameras.len()
    }

    /// Whether the rig has no camera.
    pub fn is_empty(&self) -> bool {
        self.cameras.is_empty()
    }

    /// The rays in the rig frame of pixels of camera `camera_index`: origin the camera centre in the rig frame,
    /// direction the pixel's bearing rotated into the rig frame.
    pub fn rays(&self, camera_index: usize, pixels: &[Vector2<f64>]) -> Result<Rays> {
        let (camera, pose) = match (
            self.cameras.get(camera_index),
            self.camera_from_rig.get(camera_index),
        ) {
            (Some(c), Some(p)) => (c, p),
            _ => {
                return Err(Error::InvalidInput(format!(
                    "camera index {camera_index} is out of range; the rig has {} cameras",
                    self.cameras.len()
                )))
            }
        };
        let bearings = camera.unproject_all(pixels).map_err(|(i, e)| {
            let why = match e {
                UnprojectError::NotFinite => "it is not finite",
                UnprojectError::NoConvergence => "the distortion cannot be inverted there",
            };
            Error::InvalidInput(format!(
                "pixel {i} ({}, {}) of rig camera {camera_index} cannot be unprojected: {why}",
                pixels[i].x, pixels[i].y
            ))
        })?;
        let rig_from_camera = pose.rotation.transpose();
        let directions = bearings.iter().map(|b| rig_from_camera * b).collect();
        Rays::new(vec![pose.center(); pixels.len()], directions)
    }
}
