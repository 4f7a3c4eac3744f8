//! Robust estimation: one generic LO-RANSAC loop ([`ransac`]) over an estimator trait, and the estimators of
//! central and generalized absolute pose ([`estimators`]) and of the pose from points and lines ([`pnpl`]). The validated entry points are
//! [`crate::estimate::ransac_pnp`] and [`crate::estimate::ransac_gpnp`].

pub mod estimators;
pub mod pinhole_score;
pub mod pnpl;
pub mod ransac;
pub mod scaled;

pub use ransac::{adaptive_iterations, RansacOptions, RansacResult, RansacStats};
