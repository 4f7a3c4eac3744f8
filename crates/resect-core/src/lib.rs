//! resect: camera pose estimation (space resection, PnP) for central cameras and generalized imaging devices.
//!
//! Layering, from the bottom: poses, errors, statistics and [`geometry`] (shared maths); [`camera`] models (pixels
//! to bearings or rays); [`refine`] (Levenberg-Marquardt); the solvers of [`pnp`] (central) and [`gpnp`]
//! (generalized) and the RANSAC loop of [`robust`]; the validated entry points of [`estimate`]; the
//! [`sequence`]s of frames (tracking); and
//! [`triangulation`] (forward intersection, stereo); the bounds on caller-chosen sizes in [`limits`]. See the project's `docs/architecture.md`.
#![deny(missing_docs)]

pub mod camera;
pub mod error;
pub mod estimate;
pub mod geometry;
pub mod gpnp;
pub mod limits;
pub mod metrics;
pub mod pnp;
pub mod pose;
pub mod refine;
pub mod report;
pub mod rng;
pub mod robust;
pub mod sequence;
pub mod sim;
pub mod stats;
pub mod triangulation;

pub use error::{Error, ErrorKind, FieldValue, Result};
pub use pose::Pose;
