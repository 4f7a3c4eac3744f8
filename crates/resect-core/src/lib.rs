//! resect: camera pose estimation (space resection, PnP) for central cameras and generalized imaging devices.
//!
//! Layering: camera models turn pixels into bearings (or rays); solvers work on bearings; robust estimation and
//! refinement sit on top. See the crate's `docs/` for the conventions.
#![deny(missing_docs)]

pub mod camera;
pub mod error;
pub mod gpnp;
pub mod intersect;
pub mod metrics;
pub mod pnp;
pub mod poly;
pub mod pose;
pub mod precision;
pub mod prior;
pub mod refine;
pub mod rigid;
pub mod rng;
pub mod robust;
pub mod sim;
pub mod spd;
pub mod stats;

pub use error::{Error, ErrorKind, Result};
pub use pose::Pose;
