//! What a camera model says about itself, so that everything model-independent is derived from it.
//!
//! A model is one file (`camera/pinhole.rs`, ...) that implements [`CameraModel`] (projection, its Jacobian,
//! unprojection), [`UnprojectAll`](super::UnprojectAll) (its batched unprojection and what that computes once
//! per camera) and [`ModelSpec`]: its name, its parameters in order with the ones that must be positive, a
//! plausible calibration, its construction from and export to that flat parameter list, and the COLMAP models it
//! stands for with their parameter mapping ([`Colmap`]). One line in the `models!` list of `camera/mod.rs`
//! registers it: the [`Model`](super::Model) enum and its static dispatch, [`MODELS`](super::MODELS),
//! [`COLMAP_MODELS`](super::COLMAP_MODELS), the name, parameter and validation methods of
//! [`Camera`](super::Camera), its COLMAP import and export, the binding's generic constructor and the fuzz
//! targets' choice of cameras all follow from it.

use super::{CameraModel, ImageSize};
use crate::error::{Error, Result};

/// COLMAP puts the image origin at the corner of the top-left pixel, we at its centre: ours = COLMAP's - 0.5.
pub const COLMAP_PIXEL_SHIFT: f64 = 0.5;

/// What a parameter that must be positive is, which decides the message when it is not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Positive {
    /// A focal length (any unit).
    FocalLength,
    /// A pixel size in mm.
    PixelSizeMm,
    /// Any other parameter that must be positive.
    Parameter,
}

/// Where one of our parameters comes from in a COLMAP model's parameter list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The named COLMAP parameter, as it is.
    Value(&'static str),
    /// The named COLMAP parameter, a pixel coordinate in COLMAP's convention: ours is it minus
    /// [`COLMAP_PIXEL_SHIFT`].
    Pixel(&'static str),
    /// No COLMAP parameter: ours is 0 (and a camera with another value has no such COLMAP model).
    Zero,
}

/// A COLMAP camera model (`cameras.txt`) that one of ours stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colmap {
    /// COLMAP's name (upper case).
    pub name: &'static str,
    /// COLMAP's parameters, in the order of `cameras.txt`.
    pub params: &'static [&'static str],
    /// For each of our parameters ([`ModelSpec::PARAMS`], in that order), its COLMAP source.
    pub ours: &'static [Source],
    /// Whether [`Camera::to_colmap`](super::Camera::to_colmap) writes this model: the first written model that
    /// holds the camera exactly is the one written.
    pub written: bool,
}

impl Colmap {
    fn index(&self, name: &str) -> usize {
        self.params.iter().position(|p| *p == name).expect(
            "a COLMAP source names one of the COLMAP model's parameters (checked by the tests)",
        )
    }

    /// Our parameters from COLMAP's (as many as [`Colmap::params`]; the caller checks the count).
    pub fn to_ours(&self, colmap: &[f64]) -> Vec<f64> {
        self.ours
            .iter()
            .map(|source| match *source {
                Source::Value(name) => colmap[self.index(name)],
                Source::Pixel(name) => colmap[self.index(name)] - COLMAP_PIXEL_SHIFT,
                Source::Zero => 0.0,
            })
            .collect()
    }

    /// COLMAP's parameters of ours, or `None` when this COLMAP model cannot hold them exactly (a parameter it
    /// does not have is not 0, or two of ours that it shares differ).
    pub fn from_ours(&self, ours: &[f64]) -> Option<Vec<f64>> {
        let mut colmap = vec![None; self.params.len()];
        for (source, &value) in self.ours.iter().zip(ours) {
            let (name, value) = match *source {
                Source::Zero if value == 0.0 => continue,
                Source::Zero => return None,
                Source::Value(name) => (name, value),
                Source::Pixel(name) => (name, value + COLMAP_PIXEL_SHIFT),
            };
            let slot: &mut Option<f64> = &mut colmap[self.index(name)];
            match *slot {
                Some(previous) if previous != value => return None,
                _ => *slot = Some(value),
            }
        }
        colmap.into_iter().collect()
    }
}

/// What a camera model declares about itself (see the module documentation). Registered with one line in the
/// `models!` list of `camera/mod.rs`.
pub trait ModelSpec: CameraModel + Copy {
    /// The model's name, as [`Camera::model_name`](super::Camera::model_name) and the Python `Camera.model`
    /// give it (lower case).
    const NAME: &'static str;
    /// The names of its parameters, in the order of [`ModelSpec::params`] and [`ModelSpec::from_params`].
    const PARAMS: &'static [&'static str];
    /// The parameters that must be positive, in the order they are checked (every parameter must be finite).
    const POSITIVE: &'static [(&'static str, Positive)];
    /// A plausible calibration, in the order of [`ModelSpec::PARAMS`]: the registry's tests and the fuzz
    /// targets start from it.
    const EXAMPLE: &'static [f64];
    /// The COLMAP models this one stands for, in the order [`Camera::colmap`](super::Camera::colmap) lists
    /// them; none when COLMAP has no such model.
    const COLMAP: &'static [Colmap] = &[];

    /// The model from its parameters in the order of [`ModelSpec::PARAMS`]. The caller has checked that there
    /// are as many as names and that they are finite; the checks of [`ModelSpec::POSITIVE`] come after.
    fn from_params(params: &[f64]) -> Result<Self>;

    /// Its parameters, in the order of [`ModelSpec::PARAMS`].
    fn params(&self) -> Vec<f64>;

    /// The image size when it is part of the model (the photogrammetric camera's); `None` by default.
    fn own_image_size(&self) -> Option<ImageSize> {
        None
    }
}

/// A registered model's declarations, as data ([`MODELS`](super::MODELS)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelInfo {
    /// [`ModelSpec::NAME`].
    pub name: &'static str,
    /// [`ModelSpec::PARAMS`].
    pub params: &'static [&'static str],
    /// [`ModelSpec::POSITIVE`].
    pub positive: &'static [(&'static str, Positive)],
    /// [`ModelSpec::EXAMPLE`].
    pub example: &'static [f64],
    /// [`ModelSpec::COLMAP`].
    pub colmap: &'static [Colmap],
}

impl ModelInfo {
    /// The declarations of a model.
    pub const fn of<M: ModelSpec>() -> Self {
        Self {
            name: M::NAME,
            params: M::PARAMS,
            positive: M::POSITIVE,
            example: M::EXAMPLE,
            colmap: M::COLMAP,
        }
    }
}

/// The error for a parameter list of the wrong length.
pub fn wrong_count(name: &str, params: &[&str], got: usize) -> Error {
    Error::InvalidInput(format!(
        "the {name} model takes {} parameters ({}), got {got}",
        params.len(),
        params.join(", ")
    ))
}

/// The error for a parameter that is not finite.
pub(super) fn not_finite(name: &str, param: &str, value: f64) -> Error {
    Error::InvalidInput(format!(
        "camera parameter {param} of the {name} model is {value}; every parameter must be finite"
    ))
}

/// The error for a parameter of [`ModelSpec::POSITIVE`] that is not positive.
pub(super) fn not_positive(name: &str, param: &str, kind: Positive, value: f64) -> Error {
    Error::InvalidInput(match kind {
        Positive::FocalLength => format!(
            "camera focal length {param} of the {name} model is {value}; it must be positive (give the \
             calibrated focal length)"
        ),
        Positive::PixelSizeMm => {
            format!("camera pixel size {param} is {value} mm; it must be positive")
        }
        Positive::Parameter => format!(
            "camera parameter {param} of the {name} model is {value}; it must be positive"
        ),
    })
}
