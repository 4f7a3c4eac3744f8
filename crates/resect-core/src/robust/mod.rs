//! Robust estimation: one generic LO-RANSAC loop ([`ransac`]) over an estimator trait, and the estimators of
//! central and generalized absolute pose ([`estimators`]). The validated entry points are
//! [`crate::estimate::ransac_pnp`] and [`crate::estimate::ransac_gpnp`].

pub mod estimators;
pub mod pinhole_score;
pub mod ransac;

pub use ransac::{adaptive_iterations, RansacOptions, RansacResult, RansacStats};
